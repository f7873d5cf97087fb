"""Boat models in pure numpy: rigid body, hydrodynamics, buoyancy, propulsion, foils, wind, sensors.

Frames: world ENU (x east, y north, z up); body FLU (x forward, y port, z up).  Fossen's matrices
are written in NED/FRD in the book; the diagonal terms are the same in FLU, and every place where a
sign differs is stated next to the code.  Nothing here imports pybullet or Zenoh.
"""
