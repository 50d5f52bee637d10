"""Real two-line element sets used by the examples, benchmarks, tests and docs.

Each is a ``(line1, line2)`` pair of strings, for :meth:`environment.orbit.tle.TLE.from_lines`::

    from environment.orbit import TLE
    from environment.orbit.sample_tles import ORSTED

    tle = TLE.from_lines(*ORSTED)

Keep them byte for byte as published: the parser tests check every field and both
checksums of these lines.

References
----------
Hoots, F. R. and Roehrich, R. L., *Models for Propagation of NORAD Element Sets*,
Spacetrack Report No. 3, 1980 (the two-line format).
"""

from __future__ import annotations

__all__ = ["AAUSAT2", "ORSTED"]

ORSTED: tuple[str, str] = (
    "1 25635U 99008B   02039.19776638  .00002964  00000-0  76752-3 0  5333",
    "2 25635  96.4789 110.2920 0148581  79.4653 282.3232 14.43879506155754",
)
"""Ørsted (NORAD 25635, 1999-008B), element set 533, epoch 2002-02-08 04:44:47.015 UTC:
a 96.5° LEO, 640 × 852 km (e = 0.0149), with drag (B* = 7.7e-4)."""

AAUSAT2: tuple[str, str] = (
    "1 32788U 08021F   15227.82608814  .00001480  00000-0  15110-3 0  9997",
    "2 32788  97.6474 275.2739 0011863 204.9398 155.1249 14.92031413395491",
)
"""AAUSAT-II (NORAD 32788, 2008-021F), element set 999, epoch 2015-08-15 19:49:34.015 UTC:
a 97.6° near-circular LEO, 583 × 600 km (e = 0.0012), the case study of the examples."""
