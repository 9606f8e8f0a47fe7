# TwinSat-v0 scenario 'shuttle' (the definition: SCENARIOS reads this file)
name: shuttle
description: 'Table 1''s shuttle-satellite pair (f = 2, g = 5, Ir1 = 0.288, Ir2 = 0.405) at C = 1e4, a_hat = 0.1, lt0 = 5:
  passively stable'
params:
  C: 10000.0
  f: 2.0
  g: 5.0
  Ir1: 0.2878787878787879
  Ir2: 0.4053030303030303
  a_hat: 0.1
  lt0: 5.0
env_kwargs: {}
randomize: {}
