"""Lexical forms of XML Schema types, for the FMI and SSP files that mbss writes."""

from __future__ import annotations

import math

__all__ = ["xs_double"]


def xs_double(value: float) -> str:
    """The ``xs:double`` text of ``value``.

    Finite values are written as the shortest decimal that reads back to the same float
    (``repr``); the special values as ``INF``, ``-INF`` and ``NaN`` (Python's ``inf`` and
    ``nan`` are not valid ``xs:double`` text).
    """
    value = float(value)
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"
    return repr(value)
