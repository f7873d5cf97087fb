"""Experiments that run the physics engine: the sail polar (``polar``)."""
