"""Throughput of the geomagnetic field (IGRF-14, degree 13, beside ppigrf) and of the albedo
model at its default (native TOMS 1° × 1.25°) resolution."""

from __future__ import annotations

import datetime as dt

import numpy as np

from benchmarks._harness import Row, best_time
from environment.albedo import Albedo
from environment.constants import AU
from environment.magnetic import IGRF
from environment.time import Epoch

N_FIELD = 100_000
N_ALBEDO = 2_000


def _points(n: int, rng: np.random.Generator):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    return u * (6371.0e3 + rng.uniform(300e3, 1000e3, n))[:, None]


def _field_rows() -> list[Row]:
    rng = np.random.default_rng(0)
    epoch = Epoch("2025-06-01T00:00:00Z")
    r = _points(N_FIELD, rng)
    jd_each = epoch.jd_utc(np.linspace(0.0, 86400.0, N_FIELD))
    jd_one = float(epoch.jd_utc(0.0))
    rn = np.linalg.norm(r, axis=1)
    colat = np.arccos(r[:, 2] / rn)
    lon = np.arctan2(r[:, 1], r[:, 0])
    igrf = IGRF(13)
    rows = []
    t = best_time(lambda: igrf.field_itrf(r, jd_each), repeat=3)
    rows.append(Row("magnetic", "IGRF.field_itrf deg 13, 1e5 points, own instants", N_FIELD / t, "points/s"))
    t = best_time(lambda: igrf.field_geocentric(rn, colat, lon, jd_one), repeat=3)
    rows.append(Row("magnetic", "IGRF.field_geocentric deg 13, 1e5 points, one instant",
                    N_FIELD / t, "points/s"))
    try:
        import ppigrf
    except ImportError:
        rows.append(Row("magnetic", "ppigrf.igrf_gc", float("nan"), "points/s", "ppigrf not installed"))
    else:
        when = dt.datetime(2025, 6, 1)
        args = (rn / 1e3, np.degrees(colat), np.degrees(lon), when)
        t = best_time(lambda: ppigrf.igrf_gc(*args), repeat=1, min_time=0.0)
        rows.append(Row("magnetic", "ppigrf.igrf_gc deg 13, same 1e5 points, one instant",
                        N_FIELD / t, "points/s", "reference"))
    return rows


def _albedo_rows() -> list[Row]:
    epoch = Epoch("2025-03-01T00:00:00Z")
    t = np.arange(N_ALBEDO) * 10.0
    w = 2.0 * np.pi / 5670.0
    inc = np.radians(97.6)
    r = 6921.0e3 * np.stack([np.cos(w * t), np.sin(w * t) * np.cos(inc), np.sin(w * t) * np.sin(inc)], -1)
    sun = np.tile(AU * np.array([0.9, -0.4, -0.17]), (N_ALBEDO, 1))
    jd = epoch.jd_utc(t)
    faces = np.vstack([np.eye(3), -np.eye(3)])
    shuffled = np.random.default_rng(1).permutation(N_ALBEDO)
    al = Albedo()
    rows = []
    dt_ = best_time(lambda: al.flux(r, sun, jd), repeat=2)
    rows.append(Row("albedo", "Albedo('toms').flux, 550 km orbit, 10 s steps", N_ALBEDO / dt_, "samples/s"))
    dt_ = best_time(lambda: al.irradiance(r, sun, jd, faces), repeat=2)
    rows.append(Row("albedo", "Albedo('toms').irradiance, 6 faces, 550 km orbit", N_ALBEDO / dt_,
                    "samples/s"))
    dt_ = best_time(lambda: al.flux(r[shuffled], sun, jd[shuffled]), repeat=2)
    rows.append(Row("albedo", "Albedo('toms').flux, same samples shuffled", N_ALBEDO / dt_, "samples/s"))
    return rows


def run() -> list[Row]:
    return _field_rows() + _albedo_rows()
