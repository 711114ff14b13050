"""``python -m harness`` is the ``mbss`` command line."""

from harness.cli import main

raise SystemExit(main())
