# TwinSat-v0 scenario 'shuttle-dr': the 'shuttle' scenario (base) with parameters drawn at every reset
name: shuttle-dr
base: shuttle
description: 'domain-randomized shuttle: C ~ logU(5000, 20000), Ir1 ~ U(0.23, 0.35), Ir2 ~ U(0.32, 0.49), a_hat ~ U(0.07,
  0.13), lt0 ~ U(4, 6)'
randomize:
  C:
    low: 5000.0
    high: 20000.0
    dist: log
  Ir1:
    low: 0.23
    high: 0.35
    dist: uniform
  Ir2:
    low: 0.32
    high: 0.49
    dist: uniform
  a_hat:
    low: 0.07
    high: 0.13
    dist: uniform
  lt0:
    low: 4.0
    high: 6.0
    dist: uniform
