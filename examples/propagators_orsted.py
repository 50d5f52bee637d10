"""The Ørsted TLE of the seed paper propagated by every available propagator, compared to SGP4.

Every propagator registered in ``environment.orbit.PROPAGATORS`` whose module is present is
started from the same element set (Ørsted, 8 Feb 2002) and propagated over the span (6 days
by default, 60 s steps). The script plots, against SGP4, the position difference (km) and
the angular difference of the position vectors (deg) — the comparison of the seed's
Figure 1 — and writes ``propagators_orsted.png`` to ``--out``.

Cowell integrates J2–J6, Harris–Priester drag and the Sun and Moon, with the ballistic
coefficient of the TLE's B* (``Cd A/m = 2 B*/ρ0``, ρ0 = 0.15696615 kg m⁻² ER⁻¹, the SGP4
reference density, Hoots & Roehrich 1980); DSST the same zonal field and third bodies with
that drag.

It ends with a numeric check: the two-body (Kepler) orbit through the TLE's mean elements
departs from SGP4 after one orbit by the J2 short-period terms (≈ 15 km here, already
present at the epoch) plus one orbit of the J2 secular drift of the perigee, which the
two-body model lacks while the (anomalistic) Kozai mean motion already carries the
mean-anomaly part: 2π a · (3/4) J2 (R/p)² (5cos²i − 1) ≈ 27 km for this 96.5° orbit. The
check asks for 20–80 km (measured 43.4 km).

Run: ``python examples/propagators_orsted.py --out out`` (``--span 6d --step 60s``) with leosim
installed (``pip install .``), or from the repository root with ``PYTHONPATH=.``.

References
----------
Vallado, D. A., *Fundamentals of Astrodynamics and Applications*, 4th ed., 2013, §9.6
(J2 secular rates).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

from environment.orbit import TLE, available_propagators, propagator_from_tle
from environment.orbit.force_spec import parse_force_spec
from environment.orbit.sample_tles import ORSTED
from simulation.cli.propagate import parse_duration

KEPLER_BAND_KM = (20.0, 80.0)
"""Expected |Kepler − SGP4| after one orbit, km (see the module docstring)."""


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) between the rows of ``a`` and ``b`` (robust for small angles)."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.einsum("ij,ij->i", a, b))


SGP4_RHO0 = 0.15696615
"""SGP4's reference density ρ0 in kg/m² per Earth radius (B* = ρ0 Cd A / 2m)."""
CD = 2.2


def numerical_options(tle: TLE) -> dict[str, dict]:
    """Force models of the numerical and semi-analytical propagators for this TLE."""
    area_to_mass = 2.0 * tle.bstar / SGP4_RHO0 / CD
    spec = parse_force_spec("zonal=6,drag,sun,moon")
    return {"cowell": {"forces": spec.cowell_forces(CD, area_to_mass, 1.5)},
            "dsst": spec.dsst_options(CD, area_to_mass)}


def compare(tle: TLE, t: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Position difference (m) and angular difference (rad) to SGP4 of each available propagator."""
    r_ref, _ = propagator_from_tle("sgp4", tle).propagate(t)
    options = numerical_options(tle)
    out = {}
    for name in available_propagators():
        if name == "sgp4":
            continue
        try:
            r, _ = propagator_from_tle(name, tle, **options.get(name, {})).propagate(t)
        except ValueError as exc:  # a theory that cannot follow this orbit says why
            print(f"  {name}: skipped ({exc})")
            continue
        out[name] = (np.linalg.norm(r - r_ref, axis=1), angle_between(r, r_ref))
    return out


def plot(t: np.ndarray, diffs: dict, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    days = t / 86400.0
    for name, (dr, ang) in diffs.items():
        ax1.semilogy(days, np.maximum(dr / 1e3, 1e-6), label=name)
        ax2.semilogy(days, np.maximum(np.degrees(ang), 1e-9), label=name)
    ax1.set_ylabel("|r − r_SGP4| (km)")
    ax2.set_ylabel("angle to r_SGP4 (deg)")
    ax2.set_xlabel("days since the TLE epoch (2002-02-08 04:44:47 UTC)")
    ax1.set_title("Ørsted (NORAD 25635): propagators against SGP4, GCRF")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--span", default="6d", help="propagation span (default 6d)")
    parser.add_argument("--step", default="60s", help="output step (default 60s)")
    parser.add_argument("--out", default="out", type=pathlib.Path, help="output folder (default ./out)")
    args = parser.parse_args(argv)
    span, step = parse_duration(args.span), parse_duration(args.step)
    tle = TLE.from_lines(*ORSTED, name="ORSTED")
    period = 2.0 * np.pi / tle.mean_motion
    t = np.union1d(np.arange(0.0, span + 0.5 * step, step), [period])
    print(f"Ørsted TLE, epoch {tle.epoch.isoformat(0.0, 3)}, {len(t)} instants over {span / 86400:.3g} d")
    diffs = compare(tle, t)
    for name, (dr, ang) in diffs.items():
        print(f"  {name:8s} vs sgp4: max {dr.max() / 1e3:10.3f} km, {np.degrees(ang.max()):8.4f} deg; "
              f"at the end {dr[-1] / 1e3:10.3f} km")
    args.out.mkdir(parents=True, exist_ok=True)
    png = args.out / "propagators_orsted.png"
    plot(t, diffs, png)
    print(f"plot written to {png}")
    dr_orbit = diffs["kepler"][0][np.searchsorted(t, period)] / 1e3
    lo, hi = KEPLER_BAND_KM
    ok = lo <= dr_orbit <= hi
    print(f"check: |Kepler − SGP4| after one orbit ({period / 60:.2f} min) = {dr_orbit:.2f} km, "
          f"expected {lo:g}–{hi:g} km: {'OK' if ok else 'FAILED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
