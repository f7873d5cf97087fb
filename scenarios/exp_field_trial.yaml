# Seed paper Sec. 4.3 (Fig. 7): each boat starts at rest on still water (no wind, no current, no
# waves: the seed's lake test) and runs straight ahead at its highest PWM (airboat 2000 us,
# differential 1700 us) through the boat type's mixer (throttle 1, steering 0).
#   python -m wakefield.experiments.cli field-trial --out runs/field-trial
name: exp_field_trial
description: Straight run from rest at full PWM on still water (seed Sec. 4.3)
seed: 0
duration: 25.0           # s: about 9 time constants of the airboat, 29 of the differential boat
origin: {lat_deg: -30.0827, lon_deg: -51.0566, alt_m: 0.0}   # the seed's test lake
physics:
  dt: 0.005              # s; the terminal speed changes by < 0.1 % against dt = 0.001
  field_rate_hz: 20
  output_rate_hz: 10
  control_rate_hz: 20
boats:
  - id: boat
    boat: ../boats/differential.yaml
    start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
