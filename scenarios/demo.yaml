# The walking-skeleton scenario: one differential boat (Lutra Prop) follows four waypoints on a
# river reach with a cross-channel current profile, a gusty breeze and a light wind sea.
# Run:  python3 -m wakefield run scenarios/demo.yaml      (or --inproc for one process)
name: demo
description: Differential boat on a waypoint square in current, wind and waves
seed: 42
duration: 100.0         # s of simulated time
origin: {lat_deg: -30.0474, lon_deg: -51.2327, alt_m: 0.0}   # near the seed's study site
physics:
  dt: 0.001             # s, physics step
  field_rate_hz: 20     # one batched query per field per 50 ms
  output_rate_hz: 10    # trajectory.csv rows per boat per second
fields:
  water:
    # river flowing east, 60 m wide centred on y = 0, 0.4 m/s in mid-channel, slower at the banks
    - {type: channel, point: [0.0, 0.0], direction_deg: 0.0, width: 60.0, max_speed: 0.4}
  wind:
    - {type: profile, speed: 3.0, direction_from_deg: 200.0, law: log, z0: 0.0002}
    - {type: gusts, mean_speed: 3.0, direction_from_deg: 200.0, turbulence_intensity: 0.15}
  waves:
    - {type: jonswap, hs: 0.15, tp: 2.0, direction_deg: 20.0, spreading: 10.0,
       n_frequencies: 48, n_directions: 4}
boats:
  - id: lutra
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: -10.0, yaw_deg: 0.0}
    controller:
      type: los
      speed: 1.0
      acceptance_radius: 2.0
      gains: {ki_los: 0.05}   # integral LOS: removes the cross-track offset the current causes
      waypoints: [[25.0, -10.0], [25.0, 10.0], [0.0, 10.0], [0.0, -10.0]]
