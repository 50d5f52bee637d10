"""Argument parsers shared by the ``leosim`` sub-commands."""

from __future__ import annotations

import re

import numpy as np

__all__ = ["parse_duration"]

_UNITS = {"s": 1.0, "sec": 1.0, "m": 60.0, "min": 60.0, "h": 3600.0, "d": 86400.0}
_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)(?:[eE]([+-]?\d+))?\s*([a-z]*)\s*$")


def parse_duration(text: str) -> float:
    """Seconds in a duration such as ``"6d"``, ``"90m"``, ``"3600s"``, ``"2h"`` or ``"1.5h"``.

    Units: s (or sec), m (or min), h, d; a bare number is seconds.

    Raises
    ------
    ValueError
        For anything else, or a negative or non-finite value, naming the text.
    """
    m = _DURATION.match(str(text))
    if m is None or m[3] not in ("", *_UNITS):
        raise ValueError(f"duration {text!r}: expected a number and a unit s, m, h or d (e.g. '6d', '60s')")
    value = float(m[1] + (f"e{m[2]}" if m[2] else "")) * _UNITS.get(m[3], 1.0)
    if not np.isfinite(value):
        raise ValueError(f"duration {text!r} is not finite")
    return value
