"""Attitude determination: TRIAD and q-method, MEKF, UKF and consistency tools."""

from estimators.deterministic import q_method, triad
from estimators.mekf import MEKF, GyroNoise, UpdateResult
from estimators.ukf import UKF

__all__ = ["triad", "q_method", "MEKF", "UKF", "GyroNoise", "UpdateResult"]
