"""``wakefield validate``: every number the README and docs quote, recomputed by one command.

Checks live in one module per group (``physics``, ``waves``, ``wind``, ``water``,
``experiments``, ``calibration``, ``interop``, ``benchmarks``) and register themselves with
:func:`wakefield.validate.core.check`.  ``wakefield validate --quick`` runs the cheap versions
(the test suite runs it); ``--full`` adds the long ones.  A run writes ``validation.json``,
``validation.md`` and the checks' PNGs; ``python -m wakefield.validate.readme`` rewrites the
README's generated regions from a run file (docs/validate.md).
"""

from wakefield.validate.core import CHECKS, GROUPS, Check, Context, Result, Skip, check

__all__ = ["CHECKS", "GROUPS", "Check", "Context", "Result", "Skip", "check"]
