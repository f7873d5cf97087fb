"""The physics service: boats in a pybullet world, driven by batched field queries.

``engine`` (pybullet, no Zenoh) is the world; ``simulation`` the loop that feeds it fields and
commands; ``service`` the Zenoh process around the loop.
"""
