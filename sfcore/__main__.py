"""``python -m sfcore`` is the ``sfcore`` command."""

from .runs.cli import main

raise SystemExit(main())
