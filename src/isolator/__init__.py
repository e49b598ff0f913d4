"""Reproduction of Zheng et al. (2023), dual-quaternion kinematics of a 6-DOF vibration isolator.

The conventions (order of ``x``, the sign of ``q_d``, Euler angles, units) are stated once, in
``docs/equations.md``, with the map from each equation of the paper to its function.

The names below are imported on first use (PEP 562), so ``import isolator.io`` in a workflow
script does not pay for sympy, numba and the solvers it does not need.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from .fk.batch import FKBatch, forward_kinematics_batch
    from .fk.homotopy import AssemblyModes, assembly_modes
    from .fk.reference import forward_kinematics
    from .fk.result import FKResult, TerminationCondition
    from .geometry import Geometry, load_geometry
    from .kinematics import leg_lengths

__all__ = [
    "Geometry",
    "load_geometry",
    "leg_lengths",
    "forward_kinematics",
    "forward_kinematics_batch",
    "FKBatch",
    "FKResult",
    "TerminationCondition",
    "assembly_modes",
    "AssemblyModes",
]
__version__ = "0.1.0"

_WHERE = {
    "Geometry": "geometry",
    "load_geometry": "geometry",
    "leg_lengths": "kinematics",
    "forward_kinematics": "fk.reference",
    "forward_kinematics_batch": "fk.batch",
    "FKBatch": "fk.batch",
    "FKResult": "fk.result",
    "TerminationCondition": "fk.result",
    "assembly_modes": "fk.homotopy",
    "AssemblyModes": "fk.homotopy",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        value = getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_WHERE))
