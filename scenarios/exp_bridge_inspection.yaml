# Seed paper Sec. 5.5 (Fig. 12): photo points around the two pillars of a bridge under a fast
# current and wind.  The river flows east, 40 m bank to bank, 0.8 m/s on its axis (1/7 power
# law: fastest between the pillars, slow along the banks); wind 6 m/s at 10 m from the
# north-west with gusts.  Pillars: cylinders of 1 m radius at (0, +-5).  The boat starts at the
# top (north) and visits the inspection points with the seed's orientation controller.
#   python -m wakefield.experiments.cli bridge-inspection --out runs/bridge
name: exp_bridge_inspection
description: Bridge inspection around pillars in fast current and wind (seed Sec. 5.5)
seed: 11
duration: 150.0
origin: {lat_deg: -30.0474, lon_deg: -51.2327, alt_m: 0.0}
physics:
  dt: 0.005              # s: contacts with the pillars need the finer step
  field_rate_hz: 20
  output_rate_hz: 10
  control_rate_hz: 20
fields:
  water:
    - {type: channel, point: [0.0, 0.0], direction_deg: 0.0, width: 40.0, max_speed: 0.8}
    - {type: turbulence, std: 0.08, length_scale: 6.0, time_scale: 15.0, seed: 6}
  wind:
    - {type: profile, speed: 6.0, direction_from_deg: 315.0, law: log, z0: 0.0002}
    - {type: gusts, mean_speed: 6.0, direction_from_deg: 315.0, turbulence_intensity: 0.2,
       seed: 7}
obstacles:
  - {name: pillar_north, type: cylinder, position: [0.0, 5.0, 0.0], radius: 1.0, height: 6.0}
  - {name: pillar_south, type: cylinder, position: [0.0, -5.0, 0.0], radius: 1.0, height: 6.0}
boats:
  - id: boat
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: 17.0, yaw_deg: -90.0}
    controller:
      type: orientation
      throttle: 1.0
      acceptance_radius: 1.5
      # photo points: north face, upstream (west) face of the north pillar, under the span
      # between the pillars, upstream face and south face of the south pillar, downstream
      # (east) faces of both, and back to the top
      waypoints: [[0.0, 8.5], [-3.5, 5.0], [0.0, 0.0], [-3.5, -5.0], [0.0, -8.5], [3.5, -5.0],
                  [3.5, 5.0], [0.0, 12.0]]
