"""``python -m sfcore`` is the ``sfcore`` command."""

from .cli import main

raise SystemExit(main())
