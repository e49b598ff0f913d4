"""Reproduction of Zheng et al. (2023), dual-quaternion kinematics of a 6-DOF vibration isolator.

Conventions: dual quaternions ``x = (q_r1, q_r2, q_r3, q_r0, q_d1, q_d2, q_d3, q_d0)`` (vector parts
first, scalar last); Euler angles by Eq. 17; millimetres and newtons.
"""

from .geometry import Geometry, load_geometry
from .kinematics import leg_lengths
from .solvers import FKResult, TerminationCondition, forward_kinematics

__all__ = ["Geometry", "load_geometry", "leg_lengths", "forward_kinematics", "FKResult", "TerminationCondition"]
__version__ = "0.1.0"
