"""Tests of isolator.model.printed: Eqs. 28-30 as printed against the exact derivation."""

from __future__ import annotations

import pytest
import sympy as sp

from isolator.model.exact import X_SYMBOLS, leg_equation_exact
from isolator.model.printed import derived_blocks, printed_block_structure, structure_comparison


@pytest.fixture(scope="module")
def structure():
    return structure_comparison()


def test_block_order_stated_vs_swapped(structure):
    s = structure["summary"]
    assert s["hessian_symmetric"]
    assert s["qd_qd_block_is_8I"] and not s["qr_qr_block_is_8I"]
    assert s["derived_Q12_antisymmetric"] and s["derived_Q21_equals_Q12_T"] and s["derived_Q22_symmetric"]
    # as printed, Eq. 30 is symmetric and Eq. 29 antisymmetric
    assert s["printed_Q22_symmetric"] and s["printed_Q12_antisymmetric"]
    # with x = (q_d, q_r), Eqs. 28-30 hold except the (2,3)/(3,2) entries of Eq. 30
    assert s["mismatches_swapped_x"] == [("22", 2, 3), ("22", 3, 2)]
    assert len(s["mismatches_stated_x"]) > 40


def test_eq30_entry_23_exact_difference():
    ax, ay, az, bx, by, bz = sp.symbols("a_x a_y a_z b_x b_y b_z", real=True)
    H = sp.hessian(leg_equation_exact((ax, ay, az), (bx, by, bz), 1), X_SYMBOLS)
    der = derived_blocks(H, "swapped_x")["22"]
    printed = printed_block_structure((ax, ay, az), (bx, by, bz))["22"]
    assert sp.expand(der[1, 2] + 4 * (ay * bz + az * by)) == 0
    assert sp.expand(printed[1, 2] - der[1, 2]) == sp.expand(8 * ay * bz)
