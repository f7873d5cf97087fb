# Riverside site (sites/riverside, docs/site.md): the differential boat runs down the fast canal,
# between the bridge pillars, and out into the slow basin, in the ANUGA current (HEC-RAS-layout
# plan) and the OpenFOAM wind around the bridge and buildings (VTU).  The seed's Fig. 8 crossing.
# Run:  python3 -m wakefield run scenarios/site_crossing.yaml
name: site_crossing
description: Differential boat from the canal through the bridge into the open water
seed: 7
duration: 240.0
origin: {lat_deg: -30.04736, lon_deg: -51.23269, alt_m: 0.0}   # the seed's site (30°02′50.5″ S 51°13′57.7″ W)
physics:
  dt: 0.001
  field_rate_hz: 20
  output_rate_hz: 10
fields:
  water:
    # site frame = world frame: origin_projected [0, 0]; plan time 0 = the first output (steady)
    - {type: hecras, file: ../sites/riverside/riverside.p01.hdf, origin_projected: [0.0, 0.0],
       loop: true}
  wind:
    # 5 m/s at 10 m from the west (the CFD's own reference); log profile outside the CFD box
    - type: vtu
      path: ../sites/riverside/wind.vtu
      reference_speed: 5.0
      reference_direction_from_deg: 270.0
      far_field: {type: profile, speed: 5.0, direction_from_deg: 270.0, law: log, z0: 0.01}
    - {type: gusts, mean_speed: 5.0, direction_from_deg: 270.0, turbulence_intensity: 0.1}
obstacles:
  - {name: pillar_south, type: cylinder, position: [-100.0, -5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: pillar_north, type: cylinder, position: [-100.0, 5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: bridge_deck, type: box, position: [-100.0, 0.0, 4.75], size: [6.0, 40.0, 1.5]}
boats:
  - id: lutra
    boat: ../boats/differential.yaml
    start: {x: -180.0, y: 0.0, yaw_deg: 0.0}
    controller:
      type: los
      speed: 1.2
      acceptance_radius: 3.0
      waypoints: [[-130.0, 0.0], [-70.0, 0.0], [0.0, 0.0], [40.0, -30.0], [80.0, -50.0]]
