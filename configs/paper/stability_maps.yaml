# Stability maps: the exact stable region (eigenvalues of the full model's Jacobian at its exact
# equilibrium) over (l_t0, C) and (l_t0, a_hat), with the paper's Eq. 13 boundaries drawn over it.
# One row of maps per system; Eq. 13 was derived for Ir = 1, g = 1 (class 1), class 2 shows how it
# fares outside that. Read by twinsat_gym/reproduction/stability_maps.py.
figure: stability_maps
title: "Exact stability regions and the paper's Eq. 13 boundaries"
caption: >-
  Shaded: exactly stable (max Re eig <= 1e-8 max |eig|); grey: no taut equilibrium; lines: Eq. 13.
systems:
  "class 1 (f = g = 1)": {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
  "class 2 (f = 2, g = 5)": {C: 1.0e4, f: 2.0, g: 5.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
maps:
  - {x: lt0, y: C, xs: {start: 1.0, stop: 10.0, num: 181}, ys: {start: 1.0e2, stop: 1.0e6, num: 161, spacing: log}}
  - {x: lt0, y: a_hat, xs: {start: 1.0, stop: 10.0, num: 181}, ys: {start: 0.005, stop: 0.3, num: 161, spacing: log}}
quick:
  maps:
    - {x: lt0, y: C, xs: {start: 1.0, stop: 10.0, num: 46}, ys: {start: 1.0e2, stop: 1.0e6, num: 41, spacing: log}}
    - {x: lt0, y: a_hat, xs: {start: 1.0, stop: 10.0, num: 46}, ys: {start: 0.005, stop: 0.3, num: 41, spacing: log}}
