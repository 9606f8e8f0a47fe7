# Beyond the paper: Floquet stability of the forced periodic orbit on an elliptic orbit over
# (eccentricity, lt0) for the class 1 system (f: 1.0, g: 1.0, Ir = 1; others nominal: C = 1e4,
# a_hat = 0.1, lt0 = 5). Stable (1): the taut periodic orbit exists and every multiplier is on the
# unit circle (docs/elliptic.md). Resolution: 100 x 100 (e over [0, 0.08]), 1e4 points: one
# half-orbit Newton shooting each (analysis.floquet_batch), about 50 s on this 2-core machine.
name: floquet_e_lt0_class1
description: "Floquet-stable taut periodic orbit over (eccentricity, lt0), class 1"
task: floquet
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
design:
  kind: grid
  axes:
    eccentricity: {linspace: [0.0, 0.08, 100]}
    lt0: {linspace: [1.5, 10.0, 100]}
plot: {kind: heatmap, x: eccentricity, y: lt0, z: stable, zlabel: "Floquet-stable (1) / not (0)", logy: false}
