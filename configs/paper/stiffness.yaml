# Beyond the paper's figures: the paper's whole range of the rigidity parameter. The paper gives
# C = 1e3 to 1e9 for feasible near-Earth systems and 1e5 to 1e11 in geosynchronous orbits; its
# figures use C <= 1e5. From the paper's kick (alpha1' = 0.01), the passive response and the cost
# of simulate per orbit against C, with the default method and with method="events"
# (docs/real-tethers.md). Costs are wall times of this run on this machine (one process).

figure: stiffness
title: "The rigidity parameter over the paper's range: response and cost"
caption: >-
  Nominal system (Ir = 1, a_hat = 0.1, l_t0 = 5), undamped tethers, circular orbit, from the
  equilibrium with alpha1' = 0.01. Above C ~ 1e5 the tethers go slack and snap taut.
system: {Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
C: [1.0e+3, 1.0e+4, 1.0e+5, 1.0e+6, 1.0e+7, 1.0e+8, 1.0e+9, 1.0e+10, 1.0e+11]
rates: [0.01, 0.0, 0.0, 0.0]
# the response and the timed span, orbits; samples per orbit of the response
orbits: 0.25
samples_per_orbit: 800
# the default method is timed up to this C (its cost grows like sqrt(C)); events at every C
default_up_to: 1.0e+11
quick:
  C: [1.0e+4, 1.0e+8]
  orbits: 0.01
  samples_per_orbit: 4000
