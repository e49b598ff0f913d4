"""isolator.stages.claims: the ledger stage merges the stages' verdicts files with the registry."""

from __future__ import annotations

import pytest

from isolator.ledger import Verdict, load_registry, write_verdicts
from isolator.stages.claims import run

from ..conftest import ROOT

REGISTRY = ROOT / "config" / "claims.yaml"
ERRATA = ROOT / "config" / "errata.yaml"


def test_run_merges_verdicts_and_counts(tmp_path):
    ids = [c["id"] for c in load_registry(REGISTRY)["claims"]]
    assert ids[0] == "S1" and "Y1" in ids  # two claims no erratum of config/errata.yaml touches
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    write_verdicts(a, [Verdict("S1", 1.0, "reproduced", "evidence a", abs_error=0.0, tolerance=0.5)])
    write_verdicts(b, [Verdict("Y1", 2.0, "not_reproduced", "evidence b")])
    out = run(REGISTRY, [a, b], ERRATA)
    assert [r["id"] for r in out["rows"]] == ids
    assert out["rows"][0]["verdict"] == "reproduced" and out["rows"][0]["tolerance"] == "0.5"
    assert out["rows"][ids.index("Y1")]["evidence"] == "evidence b"
    assert out["counts"] == {"reproduced": 1, "not_reproduced": 1, "inconclusive": 0, "pending": len(ids) - 2}
    # no stage decided the claims the errata touch: every erratum rescues nothing, none is in force
    assert all(t["rescues"] == "" and t["in_force"] == "no: rescues none" for t in out["errata"])
    assert out["errata_counts"] == {"total": len(ids), "as_printed": 1, "in_force": 1, "any": 1}


def test_run_refuses_an_erratum_its_stage_did_not_evaluate(tmp_path):
    a = tmp_path / "a.json"
    write_verdicts(a, [Verdict("J1", {}, "not_reproduced", "premise false")])
    with pytest.raises(ValueError, match=r"erratum E2 touches claim J1, but the stage deciding J1 did not evaluate"):
        run(REGISTRY, [a], ERRATA)


def test_run_refuses_missing_inputs_before_reading(tmp_path):
    with pytest.raises(ValueError, match=r"input files \[.*absent.json'\] do not exist"):
        run(REGISTRY, [tmp_path / "absent.json"], ERRATA)


def test_stages_derive_the_errata_readings_by_independent_routes():
    """The evidence of E3-E5 recomputed here from closed forms, E2 from exact arithmetic."""
    import math
    from fractions import Fraction

    import sympy as sp

    from isolator.stages import stiffness

    registry = load_registry(REGISTRY)
    cfg = {"k_s": 337, "k_m": 84, "rated_load": 2000, "theta_sweep_deg": {"start": 20, "stop": 60, "num": 5}}
    _, _, verdicts = stiffness.run("paper_table", cfg, registry)
    v = {x.id: x for x in verdicts}
    th = math.radians(34)
    # E3: h / sin(theta) - 2 s = 160.83 mm, 0.83 from the printed 160: not within half a printed unit
    s5 = v["S5"].under["sin_for_cos_l0"]
    assert s5["value"]["l0_mm"] == pytest.approx(100 / math.sin(th) - 18, abs=1e-12)
    assert s5["error"] == pytest.approx(0.8292, abs=1e-4) and s5["verdict"] == "not_reproduced"
    # E4: 160 -+ 7.2 / sin(theta) against 147.1 / 172.9 at 0.05
    s4 = v["S4"].under["stroke_over_sin"]
    assert s4["value"]["l_max_mm"] == pytest.approx(160 + 7.2 / math.sin(th), abs=1e-12)
    assert s4["verdict"] == "reproduced" and s4["error"] <= 0.05
    # E5: radius 84.5 (rounded) times cos(30 deg) = 73.18, within 0.05 of the printed 73.2
    g1 = v["G1"].under["radius_rounded"]
    assert g1["value"]["a"][1][0] == pytest.approx(84.5 * math.sqrt(3) / 2, abs=1e-9)
    assert g1["verdict"] == "reproduced" and v["G1"].verdict == "not_reproduced"
    # E2: the 6 x 6 leg block of Eq. 47 has determinant 2^6 prod(l_i), never 0 for lengths > 0
    lengths = [Fraction(160 + i, 1) for i in range(6)]
    assert sp.diag(*[2 * sp.Rational(x) for x in lengths]).det() == 64 * math.prod(lengths) != 0


def test_radians_reading_of_eq17_by_an_independent_rotation():
    """E7: the ik stage's R with the angles as radians equals scipy's intrinsic z-y-x rotation of those
    numbers (Eq. 17: R = Rz(gamma) Ry(beta) Rx(alpha)); the lengths computed from it leave K2's tolerance."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from isolator.geometry import load_geometry
    from isolator.stages.ik import radians_readings

    registry = load_registry(REGISTRY)
    tp, ig = {"P": [5, 15, 100], "euler_deg": [8, -5, 10]}, {"P": [9, 4, 90], "euler_deg": [11.5, 17, -11.5]}
    out = radians_readings(load_geometry("paper_table"), tp, ig, registry)
    R = Rotation.from_euler("ZYX", [10, -5, 8], degrees=False).as_matrix()
    np.testing.assert_allclose(out["K1"]["value"]["R"], R, rtol=0, atol=1e-14)
    assert out["K1"]["error"] == pytest.approx(0.0025, abs=1e-4) and out["K1"]["verdict"] == "not_reproduced"
    assert out["K2"]["verdict"] == "not_reproduced" and out["K2"]["tolerance"] == 5e-5
    assert set(out) == {"K1", "K2", "K3", "K4", "K5", "K9"}
