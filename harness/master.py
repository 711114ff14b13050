"""Kept for code written against ``harness.master.simulate``: the one run is
:func:`harness.session.simulate`."""

from .session import simulate  # noqa: F401  (the old home, an alias)
