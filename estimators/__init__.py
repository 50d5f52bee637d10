"""Attitude determination: TRIAD and q-method, MEKF, UKF and consistency tools."""
