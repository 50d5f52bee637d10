"""Attitude control: B-dot detumbling, PD and LQR pointing, MPC pointing and mode logic."""
