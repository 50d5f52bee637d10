"""Numeric models of the space environment: time, frames, ephemeris, geomagnetic field,
atmosphere, gravity, eclipse, albedo, and the orbit propagators (``environment.orbit``).

All functions take SI units and GCRF vectors unless their names say otherwise, and are
vectorised over ``(N, 3)`` positions and ``(N,)`` instants.
"""
