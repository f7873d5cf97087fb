"""MAVLink gateway: ground stations and autopilots drive the simulated boats.

See ``docs/mavlink.md``.  Importing this package selects MAVLink 2 for pymavlink.
"""

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

__all__ = ["mavlink", "mavutil"]
