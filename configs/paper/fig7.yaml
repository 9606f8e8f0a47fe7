# Fig. 7 of Kumar & Kumar: maximum amplitudes |alpha1|max, |alpha2|max against Ir (= Ir1 = Ir2),
# l_t0 and a_hat, one at a time, the others at the nominal class-1 values (class 1, C = 1e4,
# alpha1' = 0.01). Read by twinsat_gym/reproduction/fig7.py; all points run batched; unstable points are marked
# from the exact eigenvalues and the runs stop once a pitch angle passes angle_limit_deg.
figure: fig7
title: "Fig. 7: maximum librational amplitudes vs Ir, l_t0 and a_hat (class 1)"
caption: >-
  Class 1 (g = f = 1), C = 1e4, alpha_i0 = beta_0 = 0, alpha1' = 0.01, alpha2' = beta' = l' = 0:
  |alpha1|max and |alpha2|max.
system: {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
rates0: [0.01, 0.0, 0.0, 0.0]
sweeps:
  Ir: {start: -1.0, stop: 1.0, num: 41}
  lt0: {start: 1.5, stop: 10.0, num: 86}
  a_hat: {start: 0.01, stop: 0.3, num: 60, spacing: log}
run: {orbits: 10, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 30}
quick:
  sweeps: {Ir: {num: 9}, lt0: {num: 18}, a_hat: {num: 16}}
  run: {orbits: 5, samples_per_orbit: 100}
