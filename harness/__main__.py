"""``python -m harness`` is the ``mbss`` command line."""

from .cli import main

raise SystemExit(main())
