"""``python -m shapegrasp``: the command line (:func:`shapegrasp.cli.main`)."""

from .cli import main

raise SystemExit(main())
