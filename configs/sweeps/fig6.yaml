# The paper's Fig. 6 (system plot): maximum pitch amplitudes against the initial pitch rates,
# class 1 (f = g = 1), C = 1e+4, Ir = 1, lt0 = 5, a_hat = 0.1, alpha_i0 = beta0 = 0, l0' = 0.
# The paper varies the initial rates up to 0.05 ("fractions of a degree" even at 0.05). Its
# figure is a line plot; 26 rates per curve (steps of 0.002) resolve it. Three curves: alpha1'
# alone, beta' alone, and alpha1' = alpha2' = beta' (Fig. 2's two kinds of disturbance, plus beta').
# 78 simulations of 10 orbits each: about 3 s on 2 cores.
name: fig6
description: "max |alpha1|, |alpha2|, |beta| vs initial pitch rates (C=1e+4, Ir=1, lt0=5, a_hat=0.1, 10 orbits)"
task: simulate
seed: 0
base:
  params: {C: 1.0e+4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, a_hat: 0.1, lt0: 5.0}
  rates0: [0.0, 0.0, 0.0, 0.0]
  angles0: [0.0, 0.0, 0.0]
  orbits: 10
  samples_per_orbit: 200
  angle_limit_deg: 90
design:
  kind: grid
  blocks:
    - label: "alpha1' only"
      axes: {dalpha1: {linspace: [0.0, 0.05, 26]}}
    - label: "beta' only"
      axes: {dbeta: {linspace: [0.0, 0.05, 26]}}
    - label: "alpha1' = alpha2' = beta'"
      axes: {drates: {linspace: [0.0, 0.05, 26]}}
plot:
  kind: curves
  y: [alpha1_max_deg, alpha2_max_deg, beta_max_deg]
  ylabel: "max |angle|, deg"
reference:
  paper: "Fig. 6: initial pitch rates up to 0.05 give amplitudes of fractions of a degree"
