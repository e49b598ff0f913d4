"""Shared fixtures of the isolator.singular tests: exact geometries and locus polynomials (slow, module scope)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from isolator.singular.exact import exact_geometry
from isolator.singular.locus import orientation_locus, position_locus

CONTROL = {"perturbation_mm": 1.0, "seed": 20230562}
Q_TEST = (sp.Rational(1, 5), sp.Rational(-2, 5), sp.Rational(2, 5), sp.Rational(4, 5))  # exactly unit


def random_poses(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions around (0, 0, 100) mm and random unit quaternions (q1, q2, q3, q0)."""
    P = np.array([0.0, 0.0, 100.0]) + rng.normal(0, 20, size=(n, 3))
    q = rng.normal(size=(n, 4))
    return P, q / np.linalg.norm(q, axis=1, keepdims=True)


@pytest.fixture(scope="session")
def table():
    return exact_geometry("paper_table")


@pytest.fixture(scope="session")
def control():
    return exact_geometry("control", control=CONTROL)


@pytest.fixture(scope="session")
def table_position(table):
    return position_locus(table, Q_TEST, "t12")


@pytest.fixture(scope="session")
def table_orientation(table):
    return orientation_locus(table, (5, 15, 100), "t13")


@pytest.fixture(scope="session")
def control_position(control):
    return position_locus(control, Q_TEST, "c12")
