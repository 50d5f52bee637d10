"""An example spacecraft that exercises nearly every term of the attitude model.

For trying the model out, and for the tests and benchmarks that must exercise it: three
reaction wheels, magnetorquers, a residual dipole, a centre of mass off the geometric
centre (so drag and radiation pressure both torque the body) and a surface that absorbs,
reflects specularly and reflects diffusely. Its inertia is a homogeneous cube's, a
multiple of the identity, so its gravity-gradient torque is zero.
"""

from __future__ import annotations

import numpy as np

from symbolic.spacecraft import Spacecraft, Wheel

__all__ = ["demo_cubesat"]


def demo_cubesat() -> Spacecraft:
    """A 1U CubeSat (0.1 m cube, 1.3 kg) with three wheels and magnetorquers.

    Returns
    -------
    Spacecraft
        Homogeneous-cube inertia (:meth:`Spacecraft.cube`); wheels on the body x, y, z axes
        with rotor inertia 2e-6 kg·m², torque limit 1e-3 N·m and speed limit 600 rad/s;
        torquer limits 0.2 A·m² per axis; residual dipole (1e-3, 0, 2e-3) A·m²; centre of
        mass (2, −1, 3) mm from the geometric centre; every facet absorbs 0.5, reflects
        0.3 specularly and 0.2 diffusely (drag coefficient 2.2).
    """
    wheels = [Wheel(axis, 2e-6, 1e-3, 600.0) for axis in np.eye(3)]
    return Spacecraft.cube(
        0.1,
        1.3,
        com_offset=(0.002, -0.001, 0.003),
        absorbed=0.5,
        specular=0.3,
        diffuse=0.2,
        wheels=wheels,
        max_dipole=(0.2, 0.2, 0.2),
        residual_dipole=(1e-3, 0.0, 2e-3),
    )
