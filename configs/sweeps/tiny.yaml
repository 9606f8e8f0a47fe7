# A tiny sweep for the tests and a first try: 6 short simulations (a few seconds on 2 cores).
name: tiny
description: "max amplitudes over 1 orbit, C x initial alpha1' (class 1, Ir = 1, lt0 = 5, a_hat = 0.1)"
task: simulate
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
  rates0: [0.01, 0.0, 0.0, 0.0]
  orbits: 1
  samples_per_orbit: 50
  angle_limit_deg: 90
design:
  kind: grid
  axes:
    C: [3.0e+3, 1.0e+4]
    dalpha1: [0.005, 0.01, 0.02]
plot: {kind: curves, x: dalpha1, y: [alpha1_max_deg, alpha2_max_deg, beta_max_deg], ylabel: "max |angle|, deg"}
