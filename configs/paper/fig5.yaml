# Fig. 5 of Kumar & Kumar: the rigidity parameter C (class 1); one panel per C, curves alpha1, alpha2, beta.
# C = 700 (below the paper's critical 750) and 1e4 are the paper's; 1e5 and 1e6 show the
# "rigid-like" merging of the three angles the text describes for larger C.
figure: fig5
title: "Fig. 5: pitch response as affected by the rigidity parameter C"
caption: >-
  Ir = 1, l_t0 = 5, a_hat = 0.1, alpha_i0 = beta_0 = 0, alpha1' = 0.01, alpha2' = beta' = l' = 0:
  curves alpha1, alpha2 and beta.
layout: angles
systems:
  "class 1 (f = g = 1)": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
cases:
  - {label: "C = 700", params: {C: 700.0}, rates0: [0.01, 0.0, 0.0, 0.0]}
  - {label: "C = 1e4", params: {C: 1.0e4}, rates0: [0.01, 0.0, 0.0, 0.0]}
  - {label: "C = 1e5", params: {C: 1.0e5}, rates0: [0.01, 0.0, 0.0, 0.0]}
  - {label: "C = 1e6", params: {C: 1.0e6}, rates0: [0.01, 0.0, 0.0, 0.0]}
run: {orbits: 5, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 90}
quick:
  run: {orbits: 3, samples_per_orbit: 100}
