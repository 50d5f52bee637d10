"""Attitude determination: TRIAD and q-method, MEKF, UKF and consistency tools."""

from estimators.deterministic import q_method, triad

__all__ = ["triad", "q_method"]
