# Fig. 6 of Kumar & Kumar (caption lost in the text): maximum librational amplitudes against the
# initial pitch rate, for alpha1', alpha2', beta' separately and all three together (class 1).
# Read by twinsat_gym/reproduction/fig6.py; every (direction, rate) is one simulation, run batched.
figure: fig6
title: "Fig. 6: maximum librational amplitudes vs initial pitch rate (class 1)"
caption: >-
  Class 1 (f = g = 1), C = 1e4, Ir = 1, l_t0 = 5, a_hat = 0.1, alpha_i0 = beta_0 = 0, l' = 0;
  initial pitch rate 0 .. 0.05 applied to alpha1', alpha2', beta' and to all three.
system: {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
rates: {start: 0.0, stop: 0.05, num: 26}
directions:
  "alpha1'": [1.0, 0.0, 0.0]
  "alpha2'": [0.0, 1.0, 0.0]
  "beta'": [0.0, 0.0, 1.0]
  "all three": [1.0, 1.0, 1.0]
run: {orbits: 10, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 60}
quick:
  rates: {num: 6}
  run: {orbits: 5, samples_per_orbit: 100}
