"""Wakefield: a simulator for unmanned surface vehicles under waves, wind and water currents.

The package ``wakefield`` is the shared core: configuration schemas, message codecs, Zenoh key
expressions, the field interface and the pure (numpy-only) physical models.  Processes live in
``services/`` (physics and the three field services) and ``gateways/`` (MAVLink, Rerun).
"""

__version__ = "0.1.0"
