"""``python -m wakefield`` is the ``wakefield`` command."""

from wakefield.cli import main

raise SystemExit(main())
