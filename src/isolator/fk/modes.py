"""What the all-modes solver returns (:func:`isolator.fk.homotopy.assembly_modes`): one :class:`Mode` per
assembly mode and the :class:`AssemblyModes` of a leg vector. Conventions are in ``docs/equations.md``."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

__all__ = ["Mode", "AssemblyModes"]

#: A mode whose endpoint condition number is above this is flagged near-singular (``Mode.singular``).
NEAR_SINGULAR_ENDPOINT_CONDITION = 1e8


@dataclass(frozen=True)
class Mode:
    """One assembly mode (one pose, ``x`` and ``-x``).

    Attributes
    ----------
    x : ndarray, shape (8,)
        Dual quaternion ``(q_r, q_d)`` (real, ``q_r0 >= 0``), or complex for a non-real mode.
    real : bool
    P_mm : ndarray (3,) or None
        Position, mm (real modes).
    R : ndarray (3, 3) or None
        Rotation (real modes).
    euler_deg : ndarray (3,) or None
        Euler angles of Eq. 17, degrees (real modes).
    max_leg_error_mm : float
        ``max_i |l_i(P, R) - l_i|`` (Eq. 46), mm; NaN for non-real modes.
    condition : float
        2-norm condition number of the scaled line Jacobian (:func:`isolator.kinematics.condition_number`,
        ``rows="scaled"``) at the pose; NaN for non-real modes.
    endpoint_condition : float
        1-norm condition number of the homotopy Jacobian at the endpoint (projective chart).
    singular : bool
        The endpoint is near-singular (``endpoint_condition >`` :data:`NEAR_SINGULAR_ENDPOINT_CONDITION`):
        two modes nearly meet here, the pose is at or near a singularity (Eq. 47).
    certified, unique_radius_mm, unique_radius_deg : bool, float, float or None
        Kantorovich certificate of :func:`isolator.fk.certificate.certify`; None where not available.
    """

    x: NDArray[Any]
    real: bool
    P_mm: FloatArray | None
    R: FloatArray | None
    euler_deg: FloatArray | None
    max_leg_error_mm: float
    condition: float
    endpoint_condition: float
    singular: bool = False
    certified: bool | None = None
    unique_radius_mm: float | None = None
    unique_radius_deg: float | None = None


@dataclass(frozen=True)
class AssemblyModes:
    """Every assembly mode of one leg vector (:func:`assembly_modes`).

    Attributes
    ----------
    modes : tuple of Mode
        Real modes (all finite modes with ``real_only=False``), real ones first, by increasing
        ``|P - P_nominal|``.
    n_complex : int
        Finite isolated modes (``+-x`` counted once), real ones included.
    n_real : int
        Real modes.
    n_at_infinity : int
        Paths that ended at infinity.
    n_singular : int
        Paths that ended at a singular (or near-singular) finite point; such points are not modes.
    failed_paths : int
        Paths that failed after the retries (never dropped silently).
    n_paths : int
        Paths tracked (= start roots).
    retries : int
        Whole-system retries with a new gamma.
    steps : ndarray
        Accepted steps per path of the last run.
    architecture_singular : bool
    message : str
    """

    modes: tuple[Mode, ...]
    n_complex: int
    n_real: int
    n_at_infinity: int
    n_singular: int
    failed_paths: int
    n_paths: int
    retries: int
    steps: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    architecture_singular: bool = False
    message: str = ""

    @property
    def real_modes(self) -> tuple[Mode, ...]:
        """The real modes."""
        return tuple(m for m in self.modes if m.real)
