# TwinSat-v0 scenario 'soft-tether' (the definition: SCENARIOS reads this file)
name: soft-tether
description: 'class 1 with C = 600 below its critical 894: passively unstable'
params:
  C: 600.0
  f: 1.0
  g: 1.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.1
  lt0: 5.0
env_kwargs: {}
randomize: {}
