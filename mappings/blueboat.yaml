# CSV mapping of the BlueBoat field trials (jankristia/BlueBoatSystemIdentification,
# sorted_data/fixed_*.csv; columns described in $WAKEFIELD_DATA/MANIFEST.md), to Wakefield's
# frames: world ENU (x east, y north), yaw CCW from east, body FLU (y to port).
time: {column: original_timestamp, scale: 0.001}   # ms -> s
position_frame: ned        # x_ned = north, y_ned = east  ->  x_east = y_ned, y_north = x_ned
x: {column: x_ned}
y: {column: y_ned}
heading: {column: yaw}     # deg, compass (CW from north): checked against the GNSS track,
heading_units: deg         #   the course over ground agrees within ~3 deg on straight runs
heading_convention: compass
surge: {column: surge}
sway: {column: sway, sign: -1}          # the dataset's sway is to starboard
yaw_rate: {column: yaw_rate, sign: -1}  # rad/s, CW positive in the dataset (= d yaw/dt)
actuators:
  # Two conventions of the dataset, found from the runs themselves:
  # * thr_left is mirrored about neutral (an inverted ESC/PWM channel): on the straight runs
  #   (218, 222) the boat goes ahead with thr_left below 1500 and thr_right above it; with the
  #   mirror, surge follows the summed T200 thrust on every run (correlation 0.92-0.97);
  # * thr_left drives the starboard thruster: the yaw rate (CCW) follows
  #   thrust(thr_left) - thrust(thr_right) (correlation +0.64 to +0.98 on the turning runs
  #   216, 220, 224, 226, 228, 232, 234), i.e. the port thruster is thr_right.
  left: {column: thr_right}
  right: {column: thr_left, invert: true, neutral_us: 1500}
rate_hz: 10
