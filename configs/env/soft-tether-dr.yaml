# TwinSat-v0 scenario 'soft-tether-dr': the 'soft-tether' scenario (base) with parameters drawn at every reset
name: soft-tether-dr
base: soft-tether
description: 'domain-randomized soft-tether: C ~ logU(400, 800), a_hat ~ U(0.08, 0.12), lt0 ~ U(4.5, 5.5)'
randomize:
  C:
    low: 400.0
    high: 800.0
    dist: log
  a_hat:
    low: 0.08
    high: 0.12
    dist: uniform
  lt0:
    low: 4.5
    high: 5.5
    dist: uniform
