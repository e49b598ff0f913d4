"""isolator.compare.compare_results: what two runs may and may not differ in (VOLATILE)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from isolator.compare import ALL, VOLATILE, compare_results, volatile_fields


def _run(root: Path, files: dict[str, str | bytes]) -> Path:
    for rel, content in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    return root


BASE = {
    "results/fk/chunk_0.csv": "pose,residual,wall_seconds\n0,1e-12,0.25\n1,2e-12,0.5\n",
    "results/ik/test_pose.json": json.dumps({"l_mm": [1.0, 2.0], "meta": {"time_ms": 3.0, "host": "a"}}),
    "results/claims/claims.csv": 'id,reproduced_value,abs_error,verdict,evidence\nF1,"{""iterations"": 19, ""time_ms"": 0.01}",0.006,not_reproduced,took 0.01 ms\nK2,5,0,reproduced,lengths\n',
    "results/report/index.html": "<p>built at 12:00</p>",
    "results/figures/fig.svg": "<svg><dc:date>2026-01-01T10:00:00</dc:date>1</svg>",
}


def test_equal_runs_apart_from_volatile_fields(tmp_path):
    a = _run(tmp_path / "a", BASE)
    changed = dict(BASE)
    changed["results/fk/chunk_0.csv"] = "pose,residual,wall_seconds\n0,1e-12,0.75\n1,2e-12,0.125\n"
    changed["results/ik/test_pose.json"] = json.dumps({"l_mm": [1.0, 2.0], "meta": {"time_ms": 9.0, "host": "b"}})
    changed["results/claims/claims.csv"] = (
        BASE["results/claims/claims.csv"].replace("0.01", "0.02").replace("0.006", "0.016")
    )
    changed["results/report/index.html"] = "<p>built at 13:00</p>"
    changed["results/figures/fig.svg"] = "<svg><dc:date>2026-01-02T11:00:00</dc:date>1</svg>"
    b = _run(tmp_path / "b", changed)
    assert compare_results(a, b) == []


@pytest.mark.parametrize(
    ("rel", "old", "new"),
    [
        ("results/fk/chunk_0.csv", "2e-12", "3e-12"),  # a data column
        ("results/ik/test_pose.json", "2.0", "2.5"),  # a data key
        ("results/claims/claims.csv", "not_reproduced", "reproduced"),  # a verdict of a timing claim
        ("results/claims/claims.csv", "19", "20"),  # iterations inside a JSON-valued cell
        ("results/claims/claims.csv", "lengths", "other"),  # evidence of a non-timing claim
        ("results/figures/fig.svg", "1</svg>", "2</svg>"),  # any other file, byte for byte
    ],
)
def test_a_real_difference_is_reported(tmp_path, rel, old, new):
    a = _run(tmp_path / "a", BASE)
    changed = dict(BASE)
    assert old in changed[rel]
    changed[rel] = changed[rel].replace(old, new, 1)
    b = _run(tmp_path / "b", changed)
    diffs = compare_results(a, b)
    assert len(diffs) == 1 and diffs[0].startswith(rel), diffs


def test_missing_file_and_npz_arrays(tmp_path):
    a = _run(tmp_path / "a", BASE)
    b = _run(tmp_path / "b", {k: v for k, v in BASE.items() if k != "results/report/index.html"})
    assert compare_results(a, b) == [f"results/report/index.html: only in {a}"]
    np.savez(a / "results" / "q.npz", Q=np.array([1.0, np.nan]))
    np.savez(b / "results" / "q.npz", Q=np.array([1.0, np.nan]))
    (b / "results" / "report").mkdir(exist_ok=True)
    (b / "results" / "report" / "index.html").write_text("other", encoding="utf-8")
    assert compare_results(a, b) == []
    np.savez(b / "results" / "q.npz", Q=np.array([1.0, 2.0]))
    assert compare_results(a, b) == ["results/q.npz: array 'Q': values differ"]
    np.savez(a / "results" / "s.npz", Z=np.zeros(3), eval_seconds=np.array([0.5]))
    np.savez(b / "results" / "s.npz", Z=np.zeros(3), eval_seconds=np.array([0.7]))
    assert compare_results(a, b) == ["results/q.npz: array 'Q': values differ"]


def test_volatile_fields_and_bad_input(tmp_path):
    assert volatile_fields("results/notebooks/fig06.ipynb") == ALL
    assert "k_s" not in {f for f in volatile_fields("results/stiffness/sizing.csv") if "@" not in f}
    assert volatile_fields("config/config.yaml", VOLATILE) == frozenset()
    with pytest.raises(ValueError, match="run_b"):
        compare_results(_run(tmp_path / "a", BASE), tmp_path / "missing")
