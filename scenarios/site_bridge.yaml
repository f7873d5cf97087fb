# Riverside site (docs/site.md): bridge inspection.  A BlueBoat visits photo points downstream,
# outside and upstream of each pillar in the fast current between the pillars and the wind under
# the deck; crossing the fast water between the pillars is where boats hit them (the seed's
# Fig. 12 reports three collisions).
# Run:  python3 -m wakefield run scenarios/site_bridge.yaml
name: site_bridge
description: BlueBoat bridge inspection around the two pillars
seed: 3
duration: 240.0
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
    - {type: gusts, mean_speed: 5.0, direction_from_deg: 270.0, turbulence_intensity: 0.15}
obstacles:
  - {name: pillar_south, type: cylinder, position: [-100.0, -5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: pillar_north, type: cylinder, position: [-100.0, 5.0, 0.5], radius: 0.75, height: 7.0}
  - {name: bridge_deck, type: box, position: [-100.0, 0.0, 4.75], size: [6.0, 40.0, 1.5]}
boats:
  - id: inspector
    boat: ../boats/blueboat.yaml
    start: {x: -85.0, y: -9.0, yaw_deg: 180.0}
    controller:
      type: los
      speed: 2.0
      acceptance_radius: 1.5
      # photo points 4 m (6 m upstream) from the pillar centres: downstream, outside, upstream
      # of the south pillar, then upstream, outside, downstream of the north one
      waypoints: [[-96.0, -5.0], [-100.0, -9.0], [-106.0, -5.0], [-106.0, 0.0], [-106.0, 5.0],
                  [-100.0, 9.0], [-96.0, 5.0], [-90.0, 0.0]]
