# Beyond the paper: Floquet stability of the forced periodic orbit on an elliptic orbit over
# (eccentricity, C) for the class 2 system (f: 2.0, g: 5.0, Ir = 1; others nominal: C = 1e4,
# a_hat = 0.1, lt0 = 5). Stable (1): the taut periodic orbit exists and every multiplier is on the
# unit circle (docs/elliptic.md). Resolution: 100 x 100 (e over [0, 0.08]), 1e4 points: one
# half-orbit Newton shooting each (analysis.floquet_batch), about 50 s on this 2-core machine.
name: floquet_e_C_class2
description: "Floquet-stable taut periodic orbit over (eccentricity, C), class 2"
task: floquet
seed: 0
base:
  params: {C: 1.0e+4, f: 2.0, g: 5.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
design:
  kind: grid
  axes:
    eccentricity: {linspace: [0.0, 0.08, 100]}
    C: {geomspace: [1.0e+3, 1.0e+5, 100]}
plot: {kind: heatmap, x: eccentricity, y: C, z: stable, zlabel: "Floquet-stable (1) / not (0)", logy: true}
