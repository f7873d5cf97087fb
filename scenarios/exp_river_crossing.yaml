# Seed paper Sec. 5.1 (Fig. 8): the differential boat leaves a narrow fast canal and crosses to
# the open water with the current and the wind behind it.  Analytic stand-in for the study site:
# the canal runs along y = 0 (16 m wide, 1.2 m/s westward on its axis, 1/7 power law), the open
# water has a slow 0.1 m/s westward drift; wind from the east, 4 m/s at 10 m, with gusts.
#   python -m wakefield.experiments.cli river-crossing --out runs/river-crossing
name: exp_river_crossing
description: From the canal to the open water with current and wind (seed Sec. 5.1)
seed: 5
duration: 200.0
origin: {lat_deg: -30.0474, lon_deg: -51.2327, alt_m: 0.0}
physics:
  dt: 0.01
  field_rate_hz: 20
  output_rate_hz: 10
  control_rate_hz: 20
fields:
  water:
    - {type: channel, point: [0.0, 0.0], direction_deg: 180.0, width: 16.0, max_speed: 1.2}
    - {type: uniform, velocity: [-0.1, 0.0]}
    - {type: turbulence, std: 0.05, length_scale: 8.0, time_scale: 20.0, seed: 3}
  wind:
    - {type: profile, speed: 4.0, direction_from_deg: 90.0, law: log, z0: 0.0002}
    - {type: gusts, mean_speed: 4.0, direction_from_deg: 90.0, turbulence_intensity: 0.15,
       seed: 5}
boats:
  - id: boat
    boat: ../boats/differential.yaml
    start: {x: 60.0, y: 0.0, yaw_deg: 180.0}
    controller:
      type: orientation
      throttle: 1.0
      acceptance_radius: 3.0
      waypoints: [[20.0, 0.0], [-40.0, 40.0]]
