"""The parts of the Gymnasium vector API that the planar and the three-axis vector envs share:
argument checks, the reset mask, the per-sub-env seeds, the ``_key`` masks of a batched info and
the rendering of every sub-env. Plain functions; each env keeps its own engine and records."""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode

__all__ = ["check_num_envs", "masked_info", "parse_autoreset_mode", "render_all", "reset_mask", "sub_env_seeds"]


def check_num_envs(num_envs) -> int:
    """The number of sub-environments, checked.

    Parameters
    ----------
    num_envs : int
        Requested number, in [1, 1_000_000].

    Returns
    -------
    int
    """
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or not 1 <= num_envs <= 10**6:
        raise ValueError(f"num_envs={num_envs!r} must be an integer in [1, 1000000]")
    return int(num_envs)


def parse_autoreset_mode(mode) -> AutoresetMode:
    """An autoreset mode from its enum or its string value.

    Parameters
    ----------
    mode : AutoresetMode or str
        NEXT_STEP, SAME_STEP or DISABLED.

    Returns
    -------
    AutoresetMode
    """
    try:
        return AutoresetMode(mode)
    except ValueError:
        raise ValueError(f"autoreset_mode={mode!r} is not one of {[m.value for m in AutoresetMode]}") from None


def reset_mask(options, n: int, started: bool) -> np.ndarray:
    """The sub-envs a ``reset`` acts on: ``options["reset_mask"]``, or all of them.

    Parameters
    ----------
    options : dict or None
        The reset options.
    n : int
        Number of sub-envs.
    started : bool
        Whether a reset has happened before (the first reset must reset every sub-env).

    Returns
    -------
    (n,) bool
    """
    if options is None or options.get("reset_mask") is None:
        return np.ones(n, dtype=bool)
    mask = np.asarray(options["reset_mask"])
    if mask.shape != (n,) or mask.dtype != bool:
        raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},), got "
                         f"{getattr(mask, 'dtype', type(mask))} shape {getattr(mask, 'shape', None)}")
    if not started and not mask.all():
        raise ValueError("options['reset_mask']: the first reset must reset every sub-environment")
    return mask


def sub_env_seeds(seed, n: int) -> list:
    """Each sub-env's seed.

    Parameters
    ----------
    seed : int, sequence of n ints/None, or None
        Int s: sub-env i gets s + i; None: every generator continues its stream.
    n : int
        Number of sub-envs.

    Returns
    -------
    list of int or None
    """
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ValueError(f"seed={seed!r} must be a non-negative integer")
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed must be an int, None or a list of {n} ints/None, got length {len(seeds)}")
    return seeds


def masked_info(info: dict, terminated: np.ndarray) -> dict:
    """A batched info with Gymnasium's ``_key`` masks: every key present in every sub-env, except
    ``termination_reason``, present where a sub-env terminated.

    Parameters
    ----------
    info : dict
        Key -> array over sub-envs.
    terminated : (n,) bool
        The step's terminations.

    Returns
    -------
    dict
    """
    true = np.ones(terminated.shape[0], dtype=bool)
    out = {}
    for key, v in info.items():
        out[key] = v
        out["_" + key] = terminated.copy() if key == "termination_reason" else true
    return out


def render_all(render_mode, render_frame, n: int):
    """``rgb_array`` frames of every sub-env, or None (with Gymnasium's warning) without a render mode.

    Parameters
    ----------
    render_mode : str or None
        The env's render mode.
    render_frame : callable
        Sub-env index -> (H, W, 3) uint8 frame.
    n : int
        Number of sub-envs.

    Returns
    -------
    tuple of numpy.ndarray or None
    """
    if render_mode is None:
        from gymnasium import logger

        logger.warn("render() called without a render_mode; use render_mode='rgb_array'")
        return None
    return tuple(render_frame(i) for i in range(n))
