# Fig. 2 of Kumar & Kumar: influence of the nature of the initial pitching rates, classes 1 and 2.
# Read by twinsat_gym/reproduction/fig2.py (yaml.safe_load, validated there; SystemParams fields named as in the paper).
figure: fig2
title: "Fig. 2: influence of the nature of pitching rates on pitch response"
caption: >-
  C = 1e4, Ir = 1, l_t0 = 5, a_hat = 0.1, alpha_i0 = beta_0 = 0: solid, alpha1' = 0.01,
  alpha2' = beta' = l' = 0; dotted, alpha1' = alpha2' = beta' = 0.01, l' = 0 (class 1 and class 2).
layout: cases
systems:
  "class 1 (f = g = 1)": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
  "class 2 (f = 2, g = 5)": {C: 1.0e4, f: 2.0, g: 5.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
cases:
  - {label: "alpha1' = 0.01", rates0: [0.01, 0.0, 0.0, 0.0], style: "-"}
  - {label: "alpha1' = alpha2' = beta' = 0.01", rates0: [0.01, 0.01, 0.01, 0.0], style: ":"}
run: {orbits: 10, samples_per_orbit: 200, rtol: 1.0e-10, atol: 1.0e-12, angle_limit_deg: 60}
quick:
  run: {orbits: 5, samples_per_orbit: 100}
