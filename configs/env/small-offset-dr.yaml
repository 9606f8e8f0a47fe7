# TwinSat-v0 scenario 'small-offset-dr': the 'small-offset' scenario (base) with parameters drawn at every reset
name: small-offset-dr
base: small-offset
description: 'domain-randomized small-offset: C ~ logU(5000, 20000), a_hat ~ U(0.01, 0.025), lt0 ~ U(4, 6)'
randomize:
  C:
    low: 5000.0
    high: 20000.0
    dist: log
  a_hat:
    low: 0.01
    high: 0.025
    dist: uniform
  lt0:
    low: 4.0
    high: 6.0
    dist: uniform
