# Beyond the paper: elliptic orbits. The critical eccentricity (the largest e with a taut,
# Floquet-stable forced periodic orbit) of classes 1 and 2 and of the Table 1 pairs, Floquet charts
# over (e, C), (e, l_t0) and (e, a_hat) for both classes, and the periodic responses at e = 0.01 and
# just below e_cr. The checks are the statements of an independent model of this system (issue 14).

figure: elliptic
title: "Beyond the paper: the twin-satellite system on an elliptic orbit"
caption: >-
  Nominal parameters (C = 1e4, Ir = 1, a_hat = 0.1, l_t0 = 5); class 1 f = g = 1, class 2 f = 2, g = 5.
  Charts: green, the taut forced periodic orbit exists and is Floquet-stable; white, it is not.
systems:
  "class 1": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
  "class 2": {C: 1.0e4, f: 2.0, g: 5.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
table1_pairs: true
critical: {bracket: [0.0, 0.1], step: 0.0025, rtol: 1.0e-3}
charts:
  eccentricity: {linspace: [0.0, 0.08, 33]}
  C: {geomspace: [1.0e+3, 1.0e+5, 25]}
  lt0: {linspace: [1.5, 10.0, 25]}
  a_hat: {geomspace: [0.02, 0.5, 25]}
# floquet_batch's options (twinsat_gym.analysis.periodic.BATCH_DEFAULTS): the half-orbit shooting's
# multipliers are exactly in reciprocal pairs at any tolerance; rtol sets their phase error (4e-4 rad)
floquet: {rtol: 1.0e-6, tol: 1.0e-5, samples: 32, max_iter: 8, max_steps: 10000}
response: {e_low: 0.01, below_critical: 0.95, orbits: 3, samples_per_orbit: 200}
quick:
  critical: {rtol: 2.0e-2, step: 0.005}
  charts: {eccentricity: {linspace: [0.0, 0.06, 4]}, C: {geomspace: [1.0e+3, 1.0e+5, 2]},
           lt0: {linspace: [2.0, 10.0, 2]}, a_hat: {geomspace: [0.02, 0.5, 2]}}
