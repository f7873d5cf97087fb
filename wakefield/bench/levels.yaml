# Disturbance levels of the GNC benchmark (docs/gnc_bench.md).  Each level is a named set of
# current, wind and wave parameters; the per-seed draw (level.py) turns it into scenario field
# specs.  Directions: current and waves toward direction_deg (counter-clockwise from east),
# wind from direction_from_deg (compass, clockwise from north); every direction is jittered
# uniformly by +- direction_jitter_deg per seed.  Speeds in m/s, lengths in m, times in s.
calm:
  description: Still water, no wind, no waves (the controller's own performance)
  current: {speed: 0.0}
  wind: {speed: 0.0}
  waves: {hs: 0.0}
moderate:
  description: A river reach on a breezy day (about the seed's Fig. 9 / Fig. 11 conditions)
  current:
    speed: 0.3             # uniform part
    direction_deg: 90.0
    direction_jitter_deg: 45.0
    turbulence_std: 0.05   # per horizontal component
    length_scale: 10.0
    time_scale: 30.0
  wind:
    speed: 4.0             # mean at 10 m, log profile (z0 = 0.2 mm, open water)
    direction_from_deg: 180.0
    direction_jitter_deg: 45.0
    turbulence_intensity: 0.15   # Kaimal gusts
  waves:
    hs: 0.08               # JONSWAP, fetch-limited wind sea on a river
    tp: 1.6
    direction_deg: 90.0
    direction_jitter_deg: 30.0
harsh:
  description: Flood conditions after a storm (the seed's bridge-inspection motivation)
  current:
    speed: 0.6
    direction_deg: 90.0
    direction_jitter_deg: 45.0
    turbulence_std: 0.12
    length_scale: 8.0
    time_scale: 20.0
  wind:
    speed: 8.0
    direction_from_deg: 180.0
    direction_jitter_deg: 45.0
    turbulence_intensity: 0.25
  waves:
    hs: 0.2
    tp: 2.2
    direction_deg: 90.0
    direction_jitter_deg: 30.0
