"""CasADi models of the spacecraft: quaternion algebra, kinematics, rigid-body and wheel
dynamics, disturbance torques, actuators, the assembled model, linearisation and code
generation. The environment enters as an input vector (the *environment sample*, layout in
:mod:`symbolic.environment_vector`).

Quaternions are scalar first, Hamilton, body → GCRF (see :mod:`symbolic.quaternion`).
"""

from symbolic.environment_vector import ENV_SLOTS, N_ENV, pack_env, unpack_env
from symbolic.fast import FastFunction
from symbolic.model import (
    DISTURBANCES,
    TORQUE_NAMES,
    GramianReport,
    Linearization,
    SpacecraftModel,
    controllability,
    observability,
    zoh,
)
from symbolic.spacecraft import Facet, Spacecraft, Wheel, box_facets

__all__ = [
    "DISTURBANCES",
    "ENV_SLOTS",
    "N_ENV",
    "TORQUE_NAMES",
    "Facet",
    "FastFunction",
    "GramianReport",
    "Linearization",
    "Spacecraft",
    "SpacecraftModel",
    "Wheel",
    "box_facets",
    "controllability",
    "observability",
    "pack_env",
    "unpack_env",
    "zoh",
]
