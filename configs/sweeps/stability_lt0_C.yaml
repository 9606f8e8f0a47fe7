# Exact linear stability over (lt0, C) for the paper's class 1 system (f = g = 1, Ir = 1,
# a_hat = 0.1), with the paper's Eq. 13 boundary drawn over it. Resolution: lt0 in steps of 0.1
# over [1, 10] (the critical length 2.034 to 0.05), C on 81 log-spaced values over [1e+2, 1e+6]
# (20 per decade: the critical C, exact 894 vs Eq. 13's 750, is resolved to about 12%).
# 7371 eigenvalue problems: about 15 s on 2 cores.
name: stability_lt0_C
description: "exact stable region over (lt0, C), class 1, Ir=1, a_hat=0.1; dashed: paper's Eq. 13"
task: stability
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
design:
  kind: grid
  axes:
    C: {geomspace: [1.0e+2, 1.0e+6, 81]}
    lt0: {arange: [1.0, 10.0, 0.1]}
plot: {kind: heatmap, x: lt0, y: C, z: stable, zlabel: "exactly stable (1) / unstable (0)", logy: true,
       contours: [eq13_stable]}
reference:
  exact: {C_crit: 894.4, lt0_crit: 2.034}
  paper: {C_crit: 750, lt0_crit: 2.0}
