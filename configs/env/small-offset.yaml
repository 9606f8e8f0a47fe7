# TwinSat-v0 scenario 'small-offset' (the definition: SCENARIOS reads this file)
name: small-offset
description: 'class 1 with a_hat = 0.02 below its critical 0.0299: passively unstable; with offset actuation (range 0.05)
  the commanded offset may cross zero'
params:
  C: 10000.0
  f: 1.0
  g: 1.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.02
  lt0: 5.0
env_kwargs: {}
randomize: {}
