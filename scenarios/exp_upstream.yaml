# Seed paper Sec. 5.2 (Fig. 9): upstream against the river current, along the bank and in
# mid-river.  The river flows west (-x), 60 m bank to bank (y = -30 .. 30), 0.6 m/s on its axis
# with a parabolic cross-channel profile (zero at the banks), plus light seeded turbulence.
# Two boats (the experiment swaps in each boat type) with the seed's orientation controller: 'bank'
# along y = 24 m (6 m off the north bank, current 0.22 m/s), 'mid' along y = 0 (0.6 m/s), 80 m
# upstream each.  The river-navigation rule: the bank run is faster.
#   python -m wakefield.experiments.cli upstream --out runs/upstream
name: exp_upstream
description: Upstream along the bank vs mid-river (seed Sec. 5.2)
seed: 7
duration: 240.0
origin: {lat_deg: -30.0474, lon_deg: -51.2327, alt_m: 0.0}
physics:
  dt: 0.01               # s; straight runs at <= 1.4 m/s: the speeds change by < 0.1 % vs 0.005
  field_rate_hz: 20
  output_rate_hz: 10
  control_rate_hz: 20
fields:
  water:
    - {type: channel, point: [0.0, 0.0], direction_deg: 180.0, width: 60.0, max_speed: 0.6,
       profile: parabolic}
    - {type: turbulence, std: 0.03, length_scale: 10.0, time_scale: 30.0, seed: 1}
boats:
  - id: bank
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: 24.0, yaw_deg: 0.0}
    controller:
      type: orientation
      throttle: 1.0
      acceptance_radius: 2.0
      waypoints: [[80.0, 24.0]]
  - id: mid
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
    controller:
      type: orientation
      throttle: 1.0
      acceptance_radius: 2.0
      waypoints: [[80.0, 0.0]]
