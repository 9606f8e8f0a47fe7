# The paper's Fig. 7 (system plots): maximum |alpha1|, |alpha2| against the mass distribution
# Ir (= Ir1 = Ir2), the tether length lt0 and the tether offset a_hat; class 1 (g = f = 1),
# C = 1e+4, alpha_i0 = beta0 = 0, alpha1' = 0.01, alpha2' = beta' = l' = 0; the others at the nominal
# Ir = 1, lt0 = 5, a_hat = 0.1. Resolution the paper's curves imply: Ir in steps of 0.1 over [-1, 1];
# lt0 in steps of 0.25 from 2 (the paper's critical length; exact 2.034) to 10; a_hat on 41
# log-spaced values over [0.01, 1] (the critical offset 0.03 falls inside). Unstable cases stop at
# |angle| > 90 deg (marked). 95 simulations of 10 orbits: a few seconds on 2 cores.
name: fig7
description: "max |alpha1|, |alpha2| vs Ir, lt0 and a_hat (class 1, C=1e+4, alpha1'=0.01, 10 orbits)"
task: simulate
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
  rates0: [0.01, 0.0, 0.0, 0.0]
  angles0: [0.0, 0.0, 0.0]
  orbits: 10
  samples_per_orbit: 200
  angle_limit_deg: 90
design:
  kind: grid
  blocks:
    - label: Ir
      axes: {Ir: {linspace: [-1.0, 1.0, 21]}}
    - label: lt0
      axes: {lt0: {arange: [2.0, 10.0, 0.25]}}
    - label: a_hat
      axes: {a_hat: {geomspace: [0.01, 1.0, 41]}}
plot:
  kind: curves
  y: [alpha1_max_deg, alpha2_max_deg]
  ylabel: "max |angle|, deg"
  logx: [a_hat]
  logy: true
reference:
  paper: "amplitudes low for all Ir; lt0 slightly above (lt0)_cr = 2 adequate; a_hat below a_cr = 0.03 unstable"
