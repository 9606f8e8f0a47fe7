# Beyond the paper: three axes. The spatial model's three-axis stability margin for the paper's
# geometry over the satellites' classical inertia plane (k1, k3; both satellites alike), and over
# the radial attachment offset h against the roll-inertia ratio jz for the paper's Ir = 1, with
# the critical offsets h_cr at radial_jz. Grids are [start, stop, num] (an even num keeps the
# marginal lines k1 = 0 and k3 = 0 off the grid). Read by twinsat_gym/reproduction/three_axis.py;
# the fuller maps, cross-track offsets and Floquet analysis: scripts/three_axis_maps.py.
figure: three_axis
title: "Beyond the paper: three-axis stability of the spatial model"
caption: >-
  Colour: signed margin (red: minus the growth rate; blue: the spectral distance to a divergence or an
  opposite-signature collision), black: stability boundary, hatched: stable but not an energy minimum.
system: {C: 1.0e4, f: 1.0, g: 1.0, Ir1: 1.0, Ir2: 1.0, lt0: 5.0, a_hat: 0.1}
inertia_map: {k1: [-0.98, 0.98, 50], k3: [-0.98, 0.98, 50]}
radial_map: {jz: [0.05, 1.95, 40], h: [0.0, 2.4, 40]}
radial_jz: [0.2, 0.5, 0.8]
quick:
  inertia_map: {k1: [-0.95, 0.95, 12], k3: [-0.95, 0.95, 12]}
  radial_map: {jz: [0.1, 1.9, 12], h: [0.0, 2.0, 12]}
