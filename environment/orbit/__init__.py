"""Orbit input (TLE, elements) and the orbit propagators, all behind one interface
(:class:`environment.orbit.base.Propagator`): ``.propagate(t) -> (r, v)`` in GCRF."""

from environment.orbit.base import DecayError, EarthOrientation, Propagator
from environment.orbit.tle import TLE, TLEError

__all__ = ["TLE", "TLEError", "DecayError", "EarthOrientation", "Propagator"]

from environment.orbit.dsst import DSSTPropagator  # noqa: E402

__all__ += ["DSSTPropagator"]
