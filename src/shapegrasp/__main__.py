"""``python -m shapegrasp``: the command line (:func:`shapegrasp.cli.main`)."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
