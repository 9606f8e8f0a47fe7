# TwinSat-v0 scenario 'class2-dr': the 'class2' scenario (base) with parameters drawn at every reset
name: class2-dr
base: class2
description: 'domain-randomized class2: C ~ logU(5000, 20000), a_hat ~ U(0.07, 0.13), f ~ U(1.5, 2.5), g ~ U(4, 6), lt0 ~
  U(4, 6)'
randomize:
  C:
    low: 5000.0
    high: 20000.0
    dist: log
  a_hat:
    low: 0.07
    high: 0.13
    dist: uniform
  f:
    low: 1.5
    high: 2.5
    dist: uniform
  g:
    low: 4.0
    high: 6.0
    dist: uniform
  lt0:
    low: 4.0
    high: 6.0
    dist: uniform
