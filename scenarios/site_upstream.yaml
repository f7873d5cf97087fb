# Riverside site (docs/site.md): two differential boats head upstream in the canal above the
# bridge (x -120 -> -180), one along the south bank (y = -10 m: 2 m deep, ~0.95 m/s) and one
# mid-canal (y = 0: 3 m deep, ~1.18 m/s); river-navigation practice says the bank run is faster.
# The seed's Fig. 9.
# Run:  python3 -m wakefield run scenarios/site_upstream.yaml
name: site_upstream
description: Upstream against the canal current, along the bank and mid-canal
seed: 11
duration: 400.0
origin: {lat_deg: -30.04736, lon_deg: -51.23269, alt_m: 0.0}   # the seed's site (30°02′50.5″ S 51°13′57.7″ W)
fields:
  water:
    - {type: hecras, file: ../sites/riverside/riverside.p01.hdf, origin_projected: [0.0, 0.0],
       loop: true}
  wind:
    - type: vtu
      path: ../sites/riverside/wind.vtu
      reference_speed: 5.0
      reference_direction_from_deg: 270.0
      far_field: {type: profile, speed: 5.0, direction_from_deg: 270.0, law: log, z0: 0.01}
obstacles:
  - {name: pillar_south, type: cylinder, position: [-100.0, -5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: pillar_north, type: cylinder, position: [-100.0, 5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: bridge_deck, type: box, position: [-100.0, 0.0, 4.75], size: [6.0, 40.0, 1.5]}
boats:
  - id: bank
    boat: ../boats/differential.yaml
    start: {x: -120.0, y: -10.0, yaw_deg: 180.0}
    controller:
      type: los
      speed: 1.4
      acceptance_radius: 3.0
      waypoints: [[-150.0, -10.0], [-180.0, -10.0]]
  - id: mid
    boat: ../boats/differential.yaml
    start: {x: -120.0, y: 0.0, yaw_deg: 180.0}
    controller:
      type: los
      speed: 1.4
      acceptance_radius: 3.0
      waypoints: [[-150.0, 0.0], [-180.0, 0.0]]
