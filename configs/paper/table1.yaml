# Table 1 of Kumar & Kumar: minimum tether lengths of five satellite pairs (C = 1e4, a_hat = 0.1).
# The pairs' physical data are twinsat_gym.presets.TABLE1 (with its documented corrections).
# lt0_scan: grid on which each pair's exact stability is scanned to bracket its critical l_t0
# (then refined by bisection, twinsat_gym.analysis.critical_value).
figure: table1
title: "Table 1: minimum tether length requirements (C = 1e4, a_hat = 0.1)"
caption: >-
  (L_0)_min = L_ref sqrt(l_t0,cr^2 - a_hat^2): paper (printed), Eq. 13's l_t0,cr = sqrt(2k), and
  the exact eigenvalue boundary for each pair's own f, g, Ir1, Ir2.
C: 1.0e4
a_hat: 0.1
systems: [light, medium, heavy, light-medium, shuttle]
lt0_scan: {start: 0.11, stop: 10.0, num: 400, spacing: log}
