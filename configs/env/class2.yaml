# TwinSat-v0 scenario 'class2' (the definition: SCENARIOS reads this file)
name: class2
description: 'the paper''s class-2 system f = 2, g = 5 (Figs. 2, 4): passively stable'
params:
  C: 10000.0
  f: 2.0
  g: 5.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.1
  lt0: 5.0
env_kwargs: {}
randomize: {}
