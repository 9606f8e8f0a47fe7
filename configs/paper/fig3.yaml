# Fig. 3 of Kumar & Kumar: the two satellites' mass distributions Ir = Ir1 = Ir2 (class 1).
figure: fig3
title: "Fig. 3: pitch response as affected by the two satellite mass distributions"
caption: >-
  C = 1e4, l_t0 = 5, a_hat = 0.1, alpha_i0 = beta_0 = 0, alpha1' = 0.01, alpha2' = beta' = l' = 0:
  Ir = 1, Ir = 0 and Ir = -1.
layout: cases
systems:
  "class 1 (f = g = 1)": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
cases:
  - {label: "Ir = 1", params: {Ir1: 1.0, Ir2: 1.0}, rates0: [0.01, 0.0, 0.0, 0.0], style: "-"}
  - {label: "Ir = 0", params: {Ir1: 0.0, Ir2: 0.0}, rates0: [0.01, 0.0, 0.0, 0.0], style: "--"}
  - {label: "Ir = -1", params: {Ir1: -1.0, Ir2: -1.0}, rates0: [0.01, 0.0, 0.0, 0.0], style: ":"}
run: {orbits: 10, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 60}
quick:
  run: {orbits: 5, samples_per_orbit: 100}
