"""Rendering of the spatial twin-satellite system with matplotlib (imported when a frame is drawn).

A frame (360 x 720 pixels, RGB uint8) has two views of the same configuration, each centred on the
system's mass centre with the local vertical up:

* left, the orbit plane (along-track z horizontal, local vertical y up): the pitch motion;
* right, the cross-track plane (orbit normal x horizontal, local vertical y up): roll, yaw and the
  line's out-of-plane angle gamma.

Each satellite is drawn as its box (the projection of its body axes, half-lengths ``box``), the
line S1-S2 dashed, the tethers from the attachment points R_i d_ij to the other satellite's mass
centre as solid lines. Not to scale: the separation is drawn at a fixed length whatever l and
attachment vectors are magnified by ``offset_gain``; angles are true.
"""

from __future__ import annotations

import math

import numpy as np

from ..spatial.params import P_D

FRAME3D_SIZE = (720, 360)  # (width, height), pixels


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    if axis == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def body_rotations(y) -> tuple:
    """The satellites' attitude matrices in the orbital frame.

    Parameters
    ----------
    y : (18,) array
        State (coordinates in the order of :data:`~twinsat_gym.spatial.model.COORDINATES`, rad).

    Returns
    -------
    (R1, R2) : (3, 3) ndarrays
        R_i = R_x(alpha_i) R_z(roll_i) R_y(yaw_i) (columns: the body axes x, y, z in orbital-frame
        components; x orbit normal, y local vertical, z along track).
    """
    return tuple(_rot(0, y[a]) @ _rot(2, y[r]) @ _rot(1, y[w]) for a, r, w in ((0, 4, 5), (1, 6, 7)))


def render_frame3d(y, p, theta: float, offset_gain: float = 4.0, title: str | None = None) -> np.ndarray:
    """One RGB frame of the spatial system, orbit plane and cross-track plane.

    Parameters
    ----------
    y : (18,) array
        State (rad, L_ref).
    p : (N_PARAMS,) array
        Parameter vector with the actuators now (its attachment vectors are drawn).
    theta : float
        Orbit angle, rad.
    offset_gain : float
        Magnification of the attachment vectors (> 0).
    title : str, optional
        Text at the top.

    Returns
    -------
    numpy.ndarray, shape (360, 720, 3), uint8
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    y = np.asarray(y, dtype=float)
    R = body_rotations(y)
    b, gm = y[2], y[8]
    e = _rot(0, b) @ np.array([math.sin(gm), math.cos(gm), 0.0])  # S1 -> S2
    sep = 1.0  # drawn separation
    c1, c2 = -0.5 * sep * e, 0.5 * sep * e
    d = np.asarray(p[P_D:P_D + 12], dtype=float).reshape(4, 3) * offset_gain / max(float(y[3]), 1e-9)
    box = np.array([0.12, 0.18, 0.12])  # half-lengths along x, y, z, in drawn units
    w, h = FRAME3D_SIZE
    fig = Figure(figsize=(w / 100, h / 100), dpi=100)
    canvas = FigureCanvasAgg(fig)
    views = (("orbit plane (pitch)", 2, "along track z"), ("cross-track plane (roll, yaw, gamma)", 0, "orbit normal x"))
    for k, (name, hor, xlabel) in enumerate(views):
        ax = fig.add_axes((0.06 + 0.5 * k, 0.1, 0.42, 0.76))
        ax.set_xlim(-0.9, 0.9)
        ax.set_ylim(-0.9, 0.9)
        ax.set_aspect("equal")
        ax.set_title(name, fontsize=8)
        ax.set_xlabel(xlabel, fontsize=7)
        ax.set_ylabel("local vertical y", fontsize=7)
        ax.tick_params(labelsize=6)
        ax.axvline(0.0, color="0.8", lw=0.8, ls=":")
        ax.plot([c1[hor], c2[hor]], [c1[1], c2[1]], color="0.5", ls="--", lw=1)
        for i, (c, Ri, col) in enumerate(((c1, R[0], "tab:blue"), (c2, R[1], "tab:orange"))):
            corners = []
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1), (1, 1)):
                v = np.zeros(3)
                v[1] = sy * box[1]
                v[hor] = sx * box[hor]
                corners.append(c + Ri @ v)
            corners = np.array(corners)
            ax.fill(corners[:, hor], corners[:, 1], color=col, alpha=0.35)
            ax.plot(corners[:, hor], corners[:, 1], color=col, lw=1.2)
            other = c2 if i == 0 else c1
            for j in range(2):
                a = c + Ri @ d[2 * i + j]
                ax.plot([a[hor], other[hor]], [a[1], other[1]], color="tab:red", lw=0.9)
    deg = math.degrees
    fig.text(0.5, 0.955, (title + "   " if title else "") + f"theta = {theta / (2 * math.pi):.3f} orbits", ha="center",
             fontsize=9)
    fig.text(0.5, 0.015, f"alpha {deg(y[0]):+.1f} {deg(y[1]):+.1f}  beta {deg(y[2]):+.1f}  roll {deg(y[4]):+.1f} "
             f"{deg(y[6]):+.1f}  yaw {deg(y[5]):+.1f} {deg(y[7]):+.1f}  gamma {deg(y[8]):+.1f} deg", ha="center",
             fontsize=7)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
    return img


__all__ = ["FRAME3D_SIZE", "body_rotations", "render_frame3d"]
