# Fig. 4 of Kumar & Kumar: tether length l_t0 = 2, 2.5, 5 for classes 1 and 2.

figure: fig4
title: "Fig. 4: pitch response as influenced by tether length"
caption: >-
  C = 1e4, Ir = 1, a_hat = 0.1, alpha_i0 = beta_0 = 0, alpha1' = 0.01, alpha2' = beta' = l' = 0:
  solid, l_t0 = 2; dotted, l_t0 = 2.5; dashed, l_t0 = 5.
layout: cases
systems:
  "class 1 (f = g = 1)": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
  "class 2 (f = 2, g = 5)": {C: 1.0e4, f: 2.0, g: 5.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
cases:
  - {label: "l_t0 = 2", params: {lt0: 2.0}, rates0: [0.01, 0.0, 0.0, 0.0], style: "-"}
  - {label: "l_t0 = 2.5", params: {lt0: 2.5}, rates0: [0.01, 0.0, 0.0, 0.0], style: ":"}
  - {label: "l_t0 = 5", params: {lt0: 5.0}, rates0: [0.01, 0.0, 0.0, 0.0], style: "--"}
run: {orbits: 10, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 30}
quick:
  run: {orbits: 5, samples_per_orbit: 100}
