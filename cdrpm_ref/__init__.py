"""cdrpm_ref: the reference Newton-Euler model of the KNTU CDRPM cable robot.

Frames: A fixed, B on the platform at its centre of mass G; SI units, radians. State layout and
the cable model are documented in :mod:`cdrpm_ref.rigid.dynamics`.
"""

from cdrpm_ref.errors import CdrpmError
from cdrpm_ref.rigid.dynamics import CableForces, CableState, Model, make_state, split_state
from cdrpm_ref.rigid.integrate import IntegrationError, Trajectory, simulate
from cdrpm_ref.rigid.robot import PAIRINGS, Robot

__all__ = [
    "PAIRINGS",
    "CableForces",
    "CableState",
    "CdrpmError",
    "IntegrationError",
    "Model",
    "Robot",
    "Trajectory",
    "make_state",
    "simulate",
    "split_state",
]
