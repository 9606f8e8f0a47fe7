# TwinSat-v0 scenario 'short-tether' (the definition: SCENARIOS reads this file)
name: short-tether
description: 'class 1 with lt0 = 1.8 below its critical 2.034: passively unstable'
params:
  C: 10000.0
  f: 1.0
  g: 1.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.1
  lt0: 1.8
env_kwargs: {}
randomize: {}
