"""The fk_convergence stage (isolator.stages.fk_convergence): the paper's case with every method, Figs. 9-11 data."""

from __future__ import annotations

import numpy as np
import pytest

from isolator.fk.methods import COMPILED_METHODS, METHODS
from isolator.ledger import load_registry
from isolator.quaternion import rotation_from_euler
from isolator.stages.fk_convergence import CONVERGENCE_COLUMNS, TRACE_COLUMNS, run, trace_table

from ..conftest import ROOT

TEST_POSE = {"P": [5, 15, 100], "euler_deg": [8, -5, 10]}
GUESS = {"P": [9, 4, 90], "euler_deg": [11.5, 17, -11.5]}


@pytest.fixture(scope="module")
def out():
    return run("paper_table", TEST_POSE, GUESS, 1e-4, 100, load_registry(ROOT / "config" / "claims.yaml"))


def test_tables_and_verdicts(out):
    conv = out["convergence"].set_index("method")
    assert tuple(out["convergence"].columns) == CONVERGENCE_COLUMNS and tuple(conv.index) == METHODS
    assert dict(conv.iterations) == {
        "broyden_paper": 100, "broyden": 18, "newton_dq": 9, "newton_euler": 7, "scipy_hybr": 32, "scipy_lm": 901,
    }  # fmt: skip
    verdicts = {v.id: v.verdict for v in out["verdicts"]}
    assert verdicts == {"F1": "not_reproduced", "F2": "reproduced", "F3": "not_reproduced", "F5": "reproduced"}
    assert len(out["eq40_checks"]) == 8


def test_traces_are_the_compiled_drivers(out):
    conv = out["convergence"].set_index("method")
    for m in METHODS:
        tr = out["traces"][m]
        assert tuple(tr.columns) == TRACE_COLUMNS and len(tr) == conv.loc[m, "iterations"] + 1
    for m in COMPILED_METHODS:
        com, ref = out["compiled"][m], out["results"][m]
        assert com.backend == "numba" and ref.backend == "numpy"
        P_ref = np.asarray(TEST_POSE["P"], dtype=float)
        R_ref = rotation_from_euler(TEST_POSE["euler_deg"], degrees=True)
        assert out["traces"][m].equals(trace_table(com, P_ref, R_ref))
        # compiled vs reference: the column of the table, and an independent recomputation
        a, b = ref.native_iterates, com.native_iterates
        diff = np.max(np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1))
        assert conv.loc[m, "compiled_max_rel_diff"] == diff and 0 < diff <= 1e-9
    assert conv.loc[["scipy_hybr", "scipy_lm"], "compiled_max_rel_diff"].isna().all()


def test_unknown_method_rejected():
    with pytest.raises(ValueError, match="method"):
        run("paper_table", TEST_POSE, GUESS, 1e-4, 100, {}, methods=("newton_dq", "bisection"))


def test_certificates_table(out):
    """results/fk/certificates.csv: every converged answer of the paper's case is certified and is the test pose."""
    from isolator.stages.fk_convergence import CERTIFICATE_COLUMNS

    cert = out["certificates"].set_index("method")
    assert tuple(out["certificates"].columns) == CERTIFICATE_COLUMNS and tuple(cert.index) == METHODS
    conv = out["convergence"].set_index("method")
    assert (cert.converged == conv.converged).all()
    assert (cert.certified == (conv.converged & (cert.h <= 0.5))).all()
    ok = cert[cert.certified]
    assert set(ok.index) == {"broyden", "newton_dq", "newton_euler"} and ok.is_test_pose.all()
    assert (ok.distance_to_test_pose <= ok.existence_radius).all() and (ok.unique_radius_mm > 1.0).all()
    assert (cert[~cert.certified].unique_radius_mm == 0.0).all()
