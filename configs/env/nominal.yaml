# TwinSat-v0 scenario 'nominal' (the definition: SCENARIOS reads this file)
name: nominal
description: 'the paper''s nominal class-1 system (Fig. 2): C = 1e4, Ir = 1, lt0 = 5, a_hat = 0.1; passively stable'
params:
  C: 10000.0
  f: 1.0
  g: 1.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.1
  lt0: 5.0
env_kwargs: {}
randomize: {}
