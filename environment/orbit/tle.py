"""NORAD two-line element sets: parsing with checksums, alpha-5 catalogue numbers, files.

Column numbers below are 1-based and inclusive, as in the format's definition (Hoots &
Roehrich 1980, Spacetrack Report #3, and CelesTrak's "NORAD Two-Line Element Set Format").
Every malformed field raises :class:`TLEError` naming the line, the columns, the field and
the text found, e.g. ``line 2, cols 27-33 (eccentricity): 'O148581' is not a number``.
"""

from __future__ import annotations

import datetime as _dt
import math
import pathlib
from dataclasses import dataclass, field

from environment.time import Epoch

__all__ = ["TLE", "TLEError", "checksum"]

_ALPHA5 = "ABCDEFGHJKLMNPQRSTUVWXYZ"  # letters of the alpha-5 scheme (no I, no O)


class TLEError(ValueError):
    """A two-line element set that cannot be read; the message names line, columns and field."""


def checksum(line: str) -> int:
    """Modulo-10 checksum of the first 68 columns: digits count their value, '-' counts 1."""
    return sum(int(c) if c.isdigit() else 1 if c == "-" else 0 for c in line[:68]) % 10


def _number(text: str, lineno: int, c0: int, c1: int, name: str, kind=float):
    s = text.strip()
    try:
        if not s or "_" in s or (kind is int and not s.isdigit()):
            raise ValueError  # Python's int()/float() would accept '1_0' and signs
        value = kind(s)
    except ValueError:
        raise TLEError(f"line {lineno}, cols {c0}-{c1} ({name}): {text!r} is not a number") from None
    if kind is float and not math.isfinite(value):
        raise TLEError(f"line {lineno}, cols {c0}-{c1} ({name}): {text!r} is not a number")
    return value


def _implied_decimal(line: str, lineno: int, c0: int, c1: int, name: str) -> float:
    """Fields like ' 12345-3' meaning 0.12345e-3 (sign, mantissa, signed exponent)."""
    text = line[c0 - 1 : c1]
    s = text.strip()
    if s in ("", "0", "00000-0", "00000+0", "-00000-0", "+00000-0", "00000 0"):
        return 0.0
    sign = -1.0 if s[0] == "-" else 1.0
    s = s.lstrip("+-")
    if len(s) < 3 or s[-2] not in "+-" or not s[-1].isdigit() or not s[:-2].strip().isdigit():
        raise TLEError(f"line {lineno}, cols {c0}-{c1} ({name}): {text!r} is not a number")
    mantissa = float("0." + s[:-2].strip())
    exponent = int(s[-2:])
    return sign * mantissa * 10.0**exponent


def _catalogue_number(text: str, lineno: int) -> int:
    s = text.strip()
    if len(s) == 5 and s[0].upper() in _ALPHA5 and s[1:].isdigit():
        return (10 + _ALPHA5.index(s[0].upper())) * 10000 + int(s[1:])
    if s.isdigit():
        return int(s)
    raise TLEError(f"line {lineno}, cols 3-7 (catalogue number): {text!r} is not a number")


def _epoch(year2: int, day: float, text: str) -> Epoch:
    if not (1.0 <= day < 367.0):
        raise TLEError(f"line 1, cols 19-32 (epoch): day of year {day!r} in {text!r} is out of range")
    year = 1900 + year2 if year2 >= 57 else 2000 + year2
    start = _dt.datetime(year, 1, 1)
    # keep sub-microsecond precision out of datetime: whole microseconds, the rest added in s
    us = (day - 1.0) * 86400e6
    whole = math.floor(us)
    return Epoch(start + _dt.timedelta(microseconds=whole)).shifted((us - whole) * 1e-6)


@dataclass(frozen=True)
class TLE:
    """One NORAD two-line element set (mean elements of the SGP/SGP4 theories, TEME, WGS-72).

    Attributes
    ----------
    name : str
        Line 0 of a three-line set, else "".
    satnum : int
        Catalogue number (alpha-5 decoded: 'A0000' → 100000).
    classification : str
        'U', 'C' or 'S'.
    intl_designator : str
        International designator (launch year, number, piece), e.g. '99008B'.
    epoch : Epoch
        Epoch of the elements, UTC.
    ndot_over_2 : float
        First time derivative of the mean motion divided by 2, rev/day².
    nddot_over_6 : float
        Second time derivative of the mean motion divided by 6, rev/day³.
    bstar : float
        SGP4 drag term B*, 1/earth radii.
    ephemeris_type, element_number, rev_number : int
    inclination, raan, arg_perigee, mean_anomaly : float
        Mean elements, rad (TEME of epoch).
    eccentricity : float
        Mean eccentricity.
    mean_motion_rev_per_day : float
        Mean (Kozai) mean motion, rev/day.
    line1, line2 : str
        The lines as read (checksums verified).
    """

    satnum: int
    classification: str
    intl_designator: str
    epoch: Epoch
    ndot_over_2: float
    nddot_over_6: float
    bstar: float
    ephemeris_type: int
    element_number: int
    inclination: float
    raan: float
    eccentricity: float
    arg_perigee: float
    mean_anomaly: float
    mean_motion_rev_per_day: float
    rev_number: int
    line1: str = field(repr=False)
    line2: str = field(repr=False)
    name: str = ""

    @property
    def mean_motion(self) -> float:
        """Mean (Kozai) mean motion, rad/s."""
        return self.mean_motion_rev_per_day * 2.0 * math.pi / 86400.0

    @classmethod
    def from_lines(cls, line1: str, line2: str, name: str = "", verify_checksum: bool = True) -> TLE:
        """Parse a two-line element set.

        Raises
        ------
        TLEError
            For a line of the wrong length or number, a field that is not a number, a wrong
            checksum ("expected 7, found 3"), or catalogue numbers that differ between lines.
        """
        if not isinstance(line1, str) or not isinstance(line2, str):
            raise TLEError(f"TLE lines must be strings, got {type(line1).__name__}, {type(line2).__name__}")
        l1, l2 = line1.rstrip("\r\n "), line2.rstrip("\r\n ")
        for n, ln in ((1, l1), (2, l2)):
            if len(ln) != 69:
                raise TLEError(f"line {n}: expected 69 columns, found {len(ln)}: {ln!r}")
            if ln[0] != str(n) or ln[1] != " ":
                raise TLEError(f"line {n}, cols 1-2 (line number): {ln[:2]!r}, expected '{n} '")
            if not ln.isascii():
                raise TLEError(f"line {n}: non-ASCII characters in {ln!r}")
            if verify_checksum:
                found = ln[68]
                if not found.isdigit():
                    raise TLEError(f"line {n}, col 69 (checksum): {found!r} is not a digit")
                expected = checksum(ln)
                if int(found) != expected:
                    raise TLEError(f"line {n}, col 69 (checksum): expected {expected}, found {found}")
        sat1 = _catalogue_number(l1[2:7], 1)
        sat2 = _catalogue_number(l2[2:7], 2)
        if sat1 != sat2:
            raise TLEError(f"catalogue numbers differ: line 1 {l1[2:7]!r}, line 2 {l2[2:7]!r}")
        year2 = _number(l1[18:20], 1, 19, 20, "epoch year", int)
        day = _number(l1[20:32], 1, 21, 32, "epoch day", float)
        deg = math.pi / 180.0
        ecc_text = l2[26:33]
        if not ecc_text.strip().isdigit():
            raise TLEError(f"line 2, cols 27-33 (eccentricity): {ecc_text!r} is not a number")
        values = dict(
            satnum=sat1,
            classification=l1[7].strip() or "U",
            intl_designator=l1[9:17].strip(),
            epoch=_epoch(year2, day, l1[18:32]),
            ndot_over_2=_number(l1[33:43], 1, 34, 43, "first derivative of mean motion"),
            nddot_over_6=_implied_decimal(l1, 1, 45, 52, "second derivative of mean motion"),
            bstar=_implied_decimal(l1, 1, 54, 61, "B* drag term"),
            ephemeris_type=_number(l1[62] if l1[62].strip() else "0", 1, 63, 63, "ephemeris type", int),
            element_number=_number(l1[64:68] if l1[64:68].strip() else "0", 1, 65, 68,
                                   "element set number", int),
            inclination=_number(l2[8:16], 2, 9, 16, "inclination") * deg,
            raan=_number(l2[17:25], 2, 18, 25, "right ascension of the node") * deg,
            eccentricity=float("0." + ecc_text.strip()),
            arg_perigee=_number(l2[34:42], 2, 35, 42, "argument of perigee") * deg,
            mean_anomaly=_number(l2[43:51], 2, 44, 51, "mean anomaly") * deg,
            mean_motion_rev_per_day=_number(l2[52:63], 2, 53, 63, "mean motion"),
            rev_number=_number(l2[63:68] if l2[63:68].strip() else "0", 2, 64, 68,
                               "revolution number", int),
        )
        if not (0.0 <= values["inclination"] <= math.pi):
            raise TLEError(f"line 2, cols 9-16 (inclination): {l2[8:16]!r} is outside 0-180 deg")
        if values["mean_motion_rev_per_day"] <= 0.0:
            raise TLEError(f"line 2, cols 53-63 (mean motion): {l2[52:63]!r} must be positive")
        return cls(line1=l1, line2=l2, name=name.strip(), **values)

    @classmethod
    def from_text(cls, text: str) -> list[TLE]:
        """Every element set in a text of 2-line or 3-line (name line first) sets."""
        lines = [ln.rstrip() for ln in text.splitlines() if ln.strip()]
        out: list[TLE] = []
        name = ""
        i = 0
        while i < len(lines):
            ln = lines[i]
            if ln.startswith("1 ") and i + 1 < len(lines) and lines[i + 1].startswith("2 "):
                out.append(cls.from_lines(ln, lines[i + 1], name=name))
                name = ""
                i += 2
            elif ln.startswith(("1 ", "2 ")):
                raise TLEError(f"text line {i + 1}: {ln[:20]!r}... is not followed by its partner line")
            else:
                name = ln[2:] if ln.startswith("0 ") else ln
                i += 1
        return out

    @classmethod
    def from_file(cls, path) -> list[TLE]:
        """Every element set in a file of 2-line or 3-line sets (see :meth:`from_text`)."""
        p = pathlib.Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"TLE file not found: {p}")
        sets = cls.from_text(p.read_text())
        if not sets:
            raise TLEError(f"{p}: no two-line element set found")
        return sets
