# TwinSat-v0 scenario 'short-tether-dr': the 'short-tether' scenario (base) with parameters drawn at every reset
name: short-tether-dr
base: short-tether
description: 'domain-randomized short-tether: C ~ logU(5000, 20000), a_hat ~ U(0.08, 0.12), lt0 ~ U(1.6, 1.95)'
randomize:
  C:
    low: 5000.0
    high: 20000.0
    dist: log
  a_hat:
    low: 0.08
    high: 0.12
    dist: uniform
  lt0:
    low: 1.6
    high: 1.95
    dist: uniform
