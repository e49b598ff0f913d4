"""isolator.stiffness: stiffness sizing (Eqs. 41-45) and the stiffness matrix K = J^T k J."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from numpy.testing import assert_allclose

from isolator import leg_lengths
from isolator.stiffness import (
    balanced_angle_deg,
    balanced_angle_exact,
    cartesian_stiffness,
    lateral_stiffness,
    outrigger_stiffness,
    stiffness_ratios,
    vertical_stiffness,
)


def test_eq45_series_stiffness():
    k = outrigger_stiffness(337, 84)
    # independent: compliance of the spring plus two rings in series
    assert_allclose(1 / k, 1 / 337 + 1 / 84 + 1 / 84, rtol=1e-15)
    assert_allclose(k, 37.3456, atol=5e-5)


def test_eqs41_43_consistent():
    th = np.linspace(5, 85, 17)
    kz = vertical_stiffness(1.0, th)
    kx, ky = lateral_stiffness(1.0, th)
    r1, r2 = stiffness_ratios(th)
    assert_allclose(kx / kz, r1, rtol=1e-13)
    assert_allclose(ky / kz, r2, rtol=1e-13)


def test_balanced_angle_exact():
    th = balanced_angle_exact()
    assert sp.simplify(sp.Rational(2, 3) * sp.cot(th) - 1) == 0
    assert sp.simplify(sp.tan(th) - sp.Rational(2, 3)) == 0 and 0 < th.evalf() < sp.pi / 2
    assert_allclose(balanced_angle_deg(), math.degrees(math.atan(2 / 3)), rtol=1e-14)


def test_cartesian_stiffness_against_spring_energy(formula_geometry):
    """K = J^T k J equals the Hessian of the leg-spring energy (no preload) by finite differences."""
    g = formula_geometry
    k = 37.0
    P0, R0 = g.nominal_position + np.array([1.0, -2.0, 3.0]), np.eye(3)
    L0 = leg_lengths(g, P0, R0)

    def energy(t):
        th = t[3:]
        ang = np.linalg.norm(th)
        K_ = np.array([[0, -th[2], th[1]], [th[2], 0, -th[0]], [-th[1], th[0], 0]])
        R = np.eye(3) if ang == 0 else np.eye(3) + math.sin(ang) / ang * K_ + (1 - math.cos(ang)) / ang**2 * K_ @ K_
        dl = leg_lengths(g, P0 + t[:3], R @ R0) - L0
        return 0.5 * k * np.sum(dl**2)

    h = 1e-5  # the torsional entry is small: h = 1e-4 leaves a 2e-4 relative truncation error
    H = np.zeros((6, 6))
    for i in range(6):
        for j in range(6):
            e_i, e_j = np.eye(6)[i] * h, np.eye(6)[j] * h
            H[i, j] = (energy(e_i + e_j) - energy(e_i - e_j) - energy(-e_i + e_j) + energy(-e_i - e_j)) / (4 * h * h)
    assert_allclose(cartesian_stiffness(g, k, P0, R0), H, rtol=1e-4, atol=1e-3)


def test_radial_legs_give_no_torsional_stiffness(formula_geometry):
    """All six legs of the Sec. 2.2 layout lie in planes through the z axis: K_rz,rz = 0."""
    g = formula_geometry
    K = cartesian_stiffness(g, 1.0, g.nominal_position, np.eye(3))
    assert abs(K[5, 5]) < 1e-9
