# TwinSat-v0 scenario 'eccentric' (the definition: SCENARIOS reads this file)
name: eccentric
description: 'nominal class 1 on an elliptic orbit, e = 0.04 above its critical 0.036 (beyond the paper): the passive system goes slack and tumbles, the periodic LQR holds it'
params:
  C: 10000.0
  f: 1.0
  g: 1.0
  Ir1: 1.0
  Ir2: 1.0
  a_hat: 0.1
  lt0: 5.0
  eccentricity: 0.04
env_kwargs: {}
randomize: {}
