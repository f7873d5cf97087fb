# A box-shaped test hull with round numbers, for checks against closed-form hydrostatics.
# Not a real boat: every number below is chosen, not measured.
name: box_test
description: "Wall-sided box 1.0 x 0.5 x 0.3 m, 50 kg: draft 0.1 m (rho 1000), KG 0.1 m"
hull:
  length: 1.0      # m (chosen)
  beam: 0.5        # m (chosen)
  height: 0.3      # m, keel to deck (chosen)
  nx: 10           # elements along the length
  ny: 10           # elements across the beam
  restitution: 0.3
mass:
  mass: 50.0               # kg -> draft T = m / (rho L B) = 0.1 m
  cg: [0.0, 0.0, 0.1]      # KG = 0.1 m above the keel (body origin: midship, keel)
  inertia: [2.0, 5.0, 5.0] # kg m^2 about the CG (chosen: kxx = 0.2 m)
hydrodynamics:
  # chosen test values (not potential-flow results): A33 = m/2, A44 = 0.2 I44
  added_mass: [2.5, 10.0, 25.0, 0.4, 1.0, 1.0]
  # light linear damping, zeta = D / (2 sqrt(k (M + A))) = 0.05 in heave and roll:
  # heave k = rho g L B = 4905 N/m, M + A = 75 kg -> D33 = 0.05 * 2 * sqrt(4905 * 75) = 60.6
  # roll k = rho g V GM_T = 1000 * 9.81 * 0.05 * 0.1583 = 77.7 N m/rad, I + A = 2.4 kg m^2
  #   -> D44 = 0.05 * 2 * sqrt(77.7 * 2.4) = 1.37
  linear_damping: [5.0, 10.0, 60.6, 1.37, 5.0, 2.0]
  quadratic_damping: [20.0, 60.0, 0.0, 0.0, 0.0, 5.0]
mixer:
  type: differential
  thrusters: [left, right]
thrusters:
  - name: left
    position: [-0.45, 0.15, 0.02]
    table: [[1500, 0.0], [2000, 20.0]]   # chosen linear curve
    reverse_ratio: 1.0
  - name: right
    position: [-0.45, -0.15, 0.02]
    table: [[1500, 0.0], [2000, 20.0]]
    reverse_ratio: 1.0
windage:
  A_F: 0.1         # beam x freeboard 0.5 x 0.2 m^2
  A_L: 0.2         # length x freeboard 1.0 x 0.2 m^2
  L_oa: 1.0
  s_H: 0.1         # centroid of A_L above the waterline, m
  ref_point: [0.0, 0.0, 0.1]   # midship at the design waterline
