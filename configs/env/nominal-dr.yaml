# TwinSat-v0 scenario 'nominal-dr': the 'nominal' scenario (base) with parameters drawn at every reset
name: nominal-dr
base: nominal
description: 'domain-randomized nominal: C ~ logU(5000, 20000), Ir1 ~ U(0.8, 1), Ir2 ~ U(0.8, 1), a_hat ~ U(0.07, 0.13), lt0
  ~ U(4, 6)'
randomize:
  C:
    low: 5000.0
    high: 20000.0
    dist: log
  Ir1:
    low: 0.8
    high: 1.0
    dist: uniform
  Ir2:
    low: 0.8
    high: 1.0
    dist: uniform
  a_hat:
    low: 0.07
    high: 0.13
    dist: uniform
  lt0:
    low: 4.0
    high: 6.0
    dist: uniform
