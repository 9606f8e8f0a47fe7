# Exact linear stability over (lt0, a_hat) for the paper's class 1 system (f = g = 1, Ir = 1,
# C = 1e+4), with the paper's Eq. 13 boundary drawn over it. Resolution: lt0 in steps of 0.1 over
# [1, 10], a_hat on 81 log-spaced values over [0.005, 0.5] (40 per decade: the critical offset,
# exact 0.02988 vs the paper's 0.03, is resolved to about 6%). 7371 eigenvalue problems.
name: stability_lt0_ahat
description: "exact stable region over (lt0, a_hat), class 1, Ir=1, C=1e+4; dashed: paper's Eq. 13"
task: stability
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
design:
  kind: grid
  axes:
    a_hat: {geomspace: [0.005, 0.5, 81]}
    lt0: {arange: [1.0, 10.0, 0.1]}
plot: {kind: heatmap, x: lt0, y: a_hat, z: stable, zlabel: "exactly stable (1) / unstable (0)", logy: true,
       contours: [eq13_stable]}
reference:
  exact: {a_hat_crit: 0.02988, lt0_crit: 2.034}
  paper: {a_hat_crit: 0.03, lt0_crit: 2.0}
