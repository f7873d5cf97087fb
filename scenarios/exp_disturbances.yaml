# Seed paper Sec. 5.4 (Fig. 11): one straight-line mission, 80 m east from (0, 0), with no
# disturbance, current only, wind only and both.  The current is a 30 m wide stream crossing the
# line at x = 40 m, flowing north at up to 0.5 m/s (1/7 power-law profile) with seeded
# turbulence; the wind blows from the south (log profile, 6 m/s at 10 m) with Kaimal gusts.
# The seed's orientation controller (bow at the waypoint) has no model of either.
#   python -m wakefield.experiments.cli disturbances --out runs/disturbances
name: exp_disturbances
description: Straight line under none / current / wind / both (seed Sec. 5.4)
seed: 3
duration: 200.0           # s: cap; the airboat (0.67 m/s) needs about 120 s in calm water
origin: {lat_deg: -30.0474, lon_deg: -51.2327, alt_m: 0.0}
physics:
  dt: 0.01
  field_rate_hz: 20
  output_rate_hz: 10
  control_rate_hz: 20
fields:
  water:
    - {type: channel, point: [40.0, 0.0], direction_deg: 90.0, width: 30.0, max_speed: 0.5}
    - {type: turbulence, std: 0.05, length_scale: 8.0, time_scale: 20.0, seed: 2}
  wind:
    - {type: profile, speed: 6.0, direction_from_deg: 180.0, law: log, z0: 0.0002}
    - {type: gusts, mean_speed: 6.0, direction_from_deg: 180.0, turbulence_intensity: 0.2,
       seed: 4}
boats:
  - id: boat
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
    controller:
      type: orientation
      throttle: 1.0
      acceptance_radius: 2.0
      waypoints: [[80.0, 0.0]]
