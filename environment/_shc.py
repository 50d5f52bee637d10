"""Reader of the SHC format of spherical-harmonic model coefficients (IGRF, CHAOS, ...).

Format (Olsen et al. 2014, the IAGA V-MOD distribution files): lines starting with ``#``
are comments; the first other line is a header ``N_MIN N_MAX N_TIMES SPLINE_ORDER N_STEP
[START END]``; the next line lists the ``N_TIMES`` epochs (decimal years); every further
line is ``n m c_1 ... c_N_TIMES``, the coefficient of degree ``n`` and order ``|m|`` at each
epoch, a Gauss coefficient g for ``m >= 0`` and h for ``m < 0``.

References
----------
Olsen, N., Lühr, H., Finlay, C. C. & Tøffner-Clausen, L. (2014), "The CHAOS-4 geomagnetic
field model", Geophys. J. Int. 197, 815–827 (the SHC file layout).
Alken, P. et al. (2021), "International Geomagnetic Reference Field: the thirteenth
generation", Earth Planets Space 73, 49.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["ShcModel", "read_shc"]


@dataclass(frozen=True)
class ShcModel:
    """Gauss coefficients of an SHC file.

    Attributes
    ----------
    epochs : numpy.ndarray, shape (K,)
        Decimal years of the coefficient sets.
    g, h : numpy.ndarray, shape (K, nmax + 1, nmax + 1)
        ``g[k, n, m]`` and ``h[k, n, m]`` at epoch ``k``, in the file's unit (nT for IGRF);
        zero where the file has no entry (n < N_MIN, m > n, h with m = 0).
    nmin, nmax : int
        Degree range of the file.
    spline_order : int
        Order of the time interpolation the file prescribes (2: piecewise linear).
    """

    epochs: np.ndarray
    g: np.ndarray
    h: np.ndarray
    nmin: int
    nmax: int
    spline_order: int


def _fail(path: Path, lineno: int, why: str):
    raise ValueError(f"{path}: line {lineno}: {why}")


def read_shc(path: str | Path) -> ShcModel:
    """Read an SHC coefficient file.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    ShcModel

    Raises
    ------
    ValueError
        Naming the file and line of a malformed header, epoch line or coefficient row, a
        degree/order outside the header's range, a repeated (n, m) or a missing one.
    """
    path = Path(path)
    lines = [
        (i + 1, ln) for i, ln in enumerate(path.read_text().splitlines())
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if len(lines) < 3:
        raise ValueError(f"{path}: no header, epoch line and coefficients found")
    (hl, header), (el, epoch_line) = lines[0], lines[1]
    fields = header.split()
    try:
        nmin, nmax, ntimes, order = (int(v) for v in fields[:4])
    except ValueError:
        _fail(path, hl, f"header {header!r} is not 'N_MIN N_MAX N_TIMES SPLINE_ORDER ...'")
    if not (1 <= nmin <= nmax and ntimes >= 1):
        _fail(path, hl, f"header {header!r} has an invalid degree range or epoch count")
    try:
        epochs = np.array([float(v) for v in epoch_line.split()])
    except ValueError:
        _fail(path, el, f"epoch line {epoch_line!r} is not a list of decimal years")
    if epochs.size != ntimes or np.any(np.diff(epochs) <= 0):
        _fail(path, el, f"expected {ntimes} increasing epochs, got {epochs.tolist()}")
    g = np.zeros((ntimes, nmax + 1, nmax + 1))
    h = np.zeros_like(g)
    seen = set()
    for lineno, ln in lines[2:]:
        parts = ln.split()
        if len(parts) != 2 + ntimes:
            _fail(path, lineno, f"expected n, m and {ntimes} coefficients, got {len(parts)} fields")
        try:
            n, m = int(parts[0]), int(parts[1])
            values = np.array([float(v) for v in parts[2:]])
        except ValueError:
            _fail(path, lineno, f"row {ln.strip()!r} is not numeric")
        if not (nmin <= n <= nmax and abs(m) <= n):
            _fail(path, lineno, f"degree/order (n={n}, m={m}) is outside 1..{nmax}, |m| <= n")
        if (n, m) in seen:
            _fail(path, lineno, f"(n={n}, m={m}) appears twice")
        seen.add((n, m))
        if m >= 0:
            g[:, n, m] = values
        else:
            h[:, n, -m] = values
    expected = {(n, m) for n in range(nmin, nmax + 1) for m in range(-n, n + 1)}
    missing = sorted(expected - seen)
    if missing:
        raise ValueError(f"{path}: coefficients missing for (n, m) = {missing[:5]}...")
    return ShcModel(epochs, g, h, nmin, nmax, order)
