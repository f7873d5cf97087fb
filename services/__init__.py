"""Wakefield's processes: each subpackage wraps library code from ``wakefield`` in a Zenoh service.

``physics`` owns the clock and the boats; ``water``, ``wind`` and ``waves`` serve one field each.
"""
