"""The GNC benchmark harness: controllers on tasks under disturbance levels, many seeds.

``controllers`` (the plug-in contract and the built-in baselines), ``tasks``, ``levels``
(``levels.yaml``), ``metrics``, ``runner`` (parallel batch, CSV and league table), ``cli``
(``wakefield bench-gnc``).  See ``docs/gnc_bench.md``.
"""
