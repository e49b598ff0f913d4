"""The fk_timing stage's binary rows (isolator.io.write_table / read_table), its bootstrap medians and its
tracking case (isolator.workspace.lissajous_path, isolator.stages.fk_timing.run_tracking)."""

from __future__ import annotations

import zipfile

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from isolator import forward_kinematics
from isolator.compare import compare_results
from isolator.io import read_table, write_table
from isolator.kinematics import leg_lengths
from isolator.quaternion import dual_quaternion_from_pose, euler_from_rotation
from isolator.stages.fk_timing import ROW_COLUMNS, TRACKING_COLUMNS, read_rows, run_tracking, write_rows
from isolator.stages.fk_timing_summary import _boot_ratio
from isolator.workspace import lissajous_path

BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}
WS = {"position_box": BOX, "orientation_bound_deg": 12, "leg_range_mm": [147.1, 172.9], "seed": 7}


def _table(n: int = 50, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    f = rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300, n)  # the whole exponent range
    f[:3] = [np.nan, np.inf, -np.inf]
    return pd.DataFrame(
        {
            "pose": np.arange(n, dtype=np.int64),
            "guess": rng.choice(["paper", "perturbed", "é-ünïcode"], n).astype(object),
            "ok": rng.random(n) < 0.5,
            "small": rng.integers(-5, 5, n).astype(np.int8),
            "value": f,
            "time_ns": rng.random(n) * 1e4,
        }
    )


def test_table_round_trip_is_exact(tmp_path):
    df = _table()
    write_table(tmp_path / "t.npz", df)
    back = read_table(tmp_path / "t.npz")
    pd.testing.assert_frame_equal(back, df, check_exact=True)
    # float64 bit for bit, NaN and infinities included; string columns as str objects
    assert back["value"].to_numpy().view(np.uint64).tolist() == df["value"].to_numpy().view(np.uint64).tolist()
    csv = tmp_path / "t.csv"
    df.to_csv(csv, index=False)
    assert back["guess"].dtype == pd.read_csv(csv)["guess"].dtype  # pandas' string dtype, as from a CSV
    assert all(isinstance(v, str) for v in back["guess"])
    with np.load(tmp_path / "t.npz") as z:  # strings stored as codes + categories
        assert z["guess"].dtype.kind == "u" and sorted(z["guess.categories"]) == sorted(set(df["guess"]))
    empty = df.iloc[:0]
    write_table(tmp_path / "e.npz", empty)
    pd.testing.assert_frame_equal(read_table(tmp_path / "e.npz"), empty.reset_index(drop=True), check_exact=True)


def test_table_errors_are_one_line(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"read_table: .*missing\.npz does not exist"):
        read_table(tmp_path / "missing.npz")
    (tmp_path / "bad.npz").write_text("pose,guess\n0,paper\n")
    with pytest.raises(ValueError, match=r"bad\.npz is not an \.npz table") as exc:
        read_table(tmp_path / "bad.npz")
    assert "\n" not in str(exc.value)
    np.savez(tmp_path / "plain.npz", pose=np.arange(3))
    with pytest.raises(ValueError, match="no __columns__ array"):
        read_table(tmp_path / "plain.npz")
    write_table(tmp_path / "t.npz", _table(5))
    with pytest.raises(ValueError, match=r"has columns \[.*\]; expected \['pose'\]"):
        read_table(tmp_path / "t.npz", columns=["pose"])
    # a truncated file (an interrupted copy) is caught, not read half
    data = (tmp_path / "t.npz").read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="cut.npz is not an .npz table"):
        read_table(tmp_path / "cut.npz")
    with zipfile.ZipFile(tmp_path / "t.npz") as z:
        members = {m: z.read(m) for m in z.namelist() if m != "time_ns.npy"}
    with zipfile.ZipFile(tmp_path / "lacking.npz", "w") as z:
        for m, b in members.items():
            z.writestr(m, b)
    with pytest.raises(ValueError, match="lacks the array of column 'time_ns'"):
        read_table(tmp_path / "lacking.npz")
    with pytest.raises(ValueError, match="missing values"):
        write_table(tmp_path / "x.npz", pd.DataFrame({"s": ["a", None]}))
    with pytest.raises(ValueError, match="dtype datetime64"):
        write_table(tmp_path / "x.npz", pd.DataFrame({"d": pd.to_datetime(["2023-01-01"])}))
    with pytest.raises(ValueError, match="reserved"):
        write_table(tmp_path / "x.npz", pd.DataFrame({"__columns__": [1]}))
    assert not (tmp_path / "x.npz").exists()  # nothing written on a bad table


def test_rows_reader_checks_the_columns(tmp_path):
    with pytest.raises(ValueError, match="columns"):
        write_rows(tmp_path / "c.npz", pd.DataFrame({"pose": [0]}))
    write_table(tmp_path / "other.npz", pd.DataFrame({"pose": [0]}))
    with pytest.raises(ValueError, match=r"other\.npz has columns \['pose'\]; expected \['chunk'"):
        read_rows([tmp_path / "other.npz"])
    with pytest.raises(FileNotFoundError, match="chunk_9.npz does not exist"):
        read_rows(str(tmp_path / "chunk_9.npz"))
    with pytest.raises(ValueError, match="no files"):
        read_rows([])
    assert len(ROW_COLUMNS) == 15


def test_compare_sees_the_binary_rows_but_not_their_times(tmp_path):
    df = _table(20)
    for run in ("a", "b"):
        (tmp_path / run / "results" / "timing").mkdir(parents=True)
    write_table(tmp_path / "a" / "results" / "timing" / "chunk_0.npz", df)
    write_table(tmp_path / "b" / "results" / "timing" / "chunk_0.npz", df.assign(time_ns=df.time_ns * 2))
    assert compare_results(tmp_path / "a", tmp_path / "b") == []
    changed = df.copy()
    changed.loc[4, "value"] = np.nextafter(changed.loc[4, "value"], np.inf)
    write_table(tmp_path / "b" / "results" / "timing" / "chunk_0.npz", changed)
    assert compare_results(tmp_path / "a", tmp_path / "b") == [
        "results/timing/chunk_0.npz: array 'value': values differ"
    ]


def test_bootstrap_medians_equal_numpy():
    rng = np.random.default_rng(3)
    for n in (2, 7, 50, 501):  # odd and even sizes, many ties (integer ticks) and none
        a = np.round(rng.random(n) * 40) * 0.37
        b = rng.random(n) + 1.0
        est, lo, hi = _boot_ratio(a, b, 40, np.random.default_rng(11), 0.9)
        r2 = np.random.default_rng(11)
        idx = r2.integers(0, n, size=(40, n))
        reps = np.median(a[idx], axis=1) / np.median(b[idx], axis=1)
        want = np.quantile(reps, [0.05, 0.95])
        assert (est, lo, hi) == (float(np.median(a) / np.median(b)), float(want[0]), float(want[1]))
    a[0] = np.nan  # NaN: numpy's own median (NaN) is used
    assert np.isnan(_boot_ratio(a, b, 5, np.random.default_rng(0), 0.9)[1])


def test_lissajous_path_is_smooth_and_inside_the_box():
    P, R = lissajous_path(BOX, 12.0, n=1000, rate_hz=1000.0, fill=0.4)
    assert P.shape == (1000, 3) and R.shape == (1000, 3, 3)
    assert np.all(np.abs(P[:, :2]) <= 0.4 * 20 + 1e-12) and np.all(np.abs(P[:, 2] - 100) <= 0.4 * 10 + 1e-12)
    eul = np.degrees(euler_from_rotation(R))
    assert np.all(np.abs(eul) <= 0.4 * 12 + 1e-9)
    # independent route: the formula at t = 0.25 s (sin(pi/2) = 1 on the x axis)
    assert_allclose(P[250, 0], 8.0, rtol=1e-12)
    assert_allclose(eul[0], [0.0, 4.8 * np.sin(0.3), 4.8 * np.sin(0.7)], rtol=1e-12, atol=1e-12)
    # at 1 kHz consecutive poses are close: < 0.2 mm and < 0.2 degrees apart
    assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) < 0.2
    assert np.max(np.abs(np.diff(eul, axis=0))) < 0.2
    for kw, msg in (({"n": 1}, "n must"), ({"rate_hz": 0.0}, "rate_hz"), ({"fill": 1.5}, "fill")):
        with pytest.raises(ValueError, match=msg):
            lissajous_path(BOX, 12.0, **kw)
    with pytest.raises(ValueError, match="orientation_bound_deg"):
        lissajous_path(BOX, 95.0)


def test_tracking_against_single_calls(paper_geometry):
    timing = {
        "methods": ["newton_dq", "broyden", "newton_euler"], "warmup": 1, "repeats": 2,
        "same_pose": {"position_mm": 0.1, "orientation_deg": 0.1},
        "tracking": {"duration_s": 0.05, "rate_hz": 1000, "fill": 0.4},
    }  # fmt: skip
    table = run_tracking(paper_geometry, WS, timing, 1e-4, 100)
    assert list(table.columns) == list(TRACKING_COLUMNS) and list(table.method) == timing["methods"]
    t = table.set_index("method")
    assert (t.poses == 50).all() and (t.in_leg_range_share == 1.0).all()
    assert (t.time_median_ns > 0).all() and (t.time_api_us > 0).all()
    # independent route: each pose solved by a single API call from the previous answer
    P, R = lissajous_path(BOX, 12.0, n=50, rate_hz=1000.0, fill=0.4)
    L = leg_lengths(paper_geometry, P, R)
    for m in ("newton_dq", "broyden"):
        x, its = dual_quaternion_from_pose(P[0], R[0]), []
        for p in range(1, 50):
            res = forward_kinematics(paper_geometry, L[p], x0=x, method=m, backend="numba")
            its.append(res.iterations)
            assert res.converged and np.max(np.abs(res.P - P[p])) < 1e-3
            x = res.x
        assert t.loc[m, "updates_mean"] == pytest.approx(np.mean(its), abs=0)
        assert t.loc[m, "updates_max"] == max(its) and t.loc[m, "updates_first_pose"] == 0
        assert t.loc[m, "on_path_share"] == 1.0 and t.loc[m, "first_off_path_pose"] == -1
    bad = dict(timing, tracking={"duration_s": 1, "rate_hz": 1000})
    with pytest.raises(ValueError, match="missing key 'fill'"):
        run_tracking(paper_geometry, WS, bad, 1e-4, 100)
    with pytest.raises(ValueError, match="unknown key 'speed'"):
        run_tracking(paper_geometry, WS, dict(timing, tracking={**timing["tracking"], "speed": 1}), 1e-4, 100)
    with pytest.raises(ValueError, match=">= 2 poses"):
        run_tracking(paper_geometry, WS, dict(timing, tracking={**timing["tracking"], "duration_s": 1e-4}), 1e-4, 100)
