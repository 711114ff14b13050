"""``python -m harness.bench [options]``: the same as ``mbss bench [options]``."""

import sys

from ..cli import main

sys.exit(main(["bench", *sys.argv[1:]]))
