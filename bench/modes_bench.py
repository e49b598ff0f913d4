"""Benchmark of all assembly modes (isolator.fk.homotopy): per leg vector, first call, multi-start Newton baseline.

Writes results/bench/modes_bench.json and prints each target met or missed by how much. Run with ``make bench``
(or ``.venv/bin/python bench/modes_bench.py [--quick]``). Times are wall times (``time.perf_counter``) of
``isolator.assembly_modes(..., certify=False)`` per leg vector with the start system cached (median over leg
vectors), on all cores and on one core (``numba.set_num_threads(1)``), and of the path tracking alone; the first
call for a new geometry is the start-system solve (compiled code already loaded). The baseline in the same run:
the compiled newton_dq driver from many random guesses per leg vector (all cores), counted as distinct real
modes found per millisecond.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from isolator.fk import homotopy as H
from isolator.fk import timer as T
from isolator.fk.compiled import batch_inputs
from isolator.geometry import Geometry, load_geometry
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import quadratic_system
from isolator.quaternion import dual_quaternion_from_pose, pose_from_dual_quaternion, rotation_from_euler
from isolator.workspace import chunk_rng, sample_poses

ROOT = Path(__file__).resolve().parents[1]
TARGETS_MS = {"paper_table": 1.0, "generic": 3.0}
TARGET_FIRST_CALL_S = 5.0
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}


def generic_geometry(seed: int) -> Geometry:
    rng = np.random.default_rng(seed)
    return Geometry("generic", rng.normal(size=(6, 3)) * 80.0, rng.normal(size=(6, 3)) * 200.0)


def leg_vectors(g: Geometry, n: int, seed: int) -> np.ndarray:
    if g.name == "paper_table":
        return sample_poses(g, n, chunk_rng(seed, 0, 1), BOX, 12).lengths
    rng = np.random.default_rng(seed)
    P = np.array([0.0, 0.0, 150.0]) + rng.uniform(-20, 20, (n, 3))
    R = rotation_from_euler(rng.uniform(-12, 12, (n, 3)), degrees=True)
    return leg_lengths(g, P, R)


def time_modes(g: Geometry, L: np.ndarray, cache: str) -> dict:
    H.assembly_modes(g, L[0], cache_dir=cache, certify=False)  # warm: start system and compiled code
    Qs, base, scale, _ = H.scaled_system(g)
    st = H.start_system(g, cache_dir=cache)
    sym = H._mirror_representatives(g, st.roots)  # the paths assembly_modes tracks (one per mirror pair)
    X0 = H._on_chart(st.roots if sym is None else st.roots[sym[0]], st.v)
    full, track, steps, failed, reals = [], [], [], 0, []
    for lengths in L:
        t0 = time.perf_counter()
        am = H.assembly_modes(g, lengths, cache_dir=cache, certify=False)
        full.append(time.perf_counter() - t0)
        c1 = H._targets(base, scale, lengths)
        t0 = time.perf_counter()
        out = H._track(Qs, st.c0, c1, st.v, X0, 1, np.exp(0.7j), H._MAX_STEPS)
        track.append(time.perf_counter() - t0)
        steps.append(out[3].mean())
        failed += am.failed_paths
        reals.append(am.n_real)
    return {
        "median_ms": 1e3 * float(np.median(full)),
        "tracking_median_ms": 1e3 * float(np.median(track)),
        "start_roots": int(st.roots.shape[0]),
        "paths": int(X0.shape[0]),
        "steps_per_path_mean": float(np.mean(steps)),
        "failed_paths": int(failed),
        "real_modes_mean": float(np.mean(reals)),
        "real_modes_per_ms": float(np.sum(reals) / (1e3 * np.sum(full))),
    }


def multistart_newton(g: Geometry, L: np.ndarray, k: int, seed: int) -> dict:
    """newton_dq from ``k`` random guesses per leg vector (all cores): distinct real modes found per ms."""
    rng = np.random.default_rng(seed)
    n = L.shape[0]
    P0 = g.nominal_position + rng.uniform(-60, 60, (n * k, 3))
    R0 = rotation_from_euler(rng.uniform(-60, 60, (n * k, 3)), degrees=True)
    X0 = np.ascontiguousarray(dual_quaternion_from_pose(P0, R0))
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Ls = batch_inputs(Q, g.a, g.b, np.repeat(L, k, axis=0))
    T.run_method("newton_dq", Qc, Cs[:16], a, b, Ls[:16], X0[:16], 1e-10, 100, timed=False)
    t0 = time.perf_counter()
    r = T.run_method("newton_dq", Qc, Cs, a, b, Ls, X0, 1e-10, 100, timed=False)
    dt = time.perf_counter() - t0
    found = 0
    for i in range(n):
        sl = slice(i * k, (i + 1) * k)
        ok = r["status"][sl] == 0
        if not ok.any():
            continue
        P, R = pose_from_dual_quaternion(r["x"][sl][ok])
        err = np.max(np.abs(leg_lengths(g, P, R) - L[i]), axis=1)
        pts = (P[:, None, :] + np.einsum("njk,ik->nij", R, g.a))[err <= 1e-6].reshape(-1, 18)
        distinct: list[np.ndarray] = []
        for p in pts:
            if not any(np.max(np.abs(p - q)) <= 1e-6 for q in distinct):
                distinct.append(p)
        found += len(distinct)
    return {"guesses_per_leg_vector": k, "ms_per_leg_vector": 1e3 * dt / n,
            "real_modes_found_mean": found / n, "real_modes_per_ms": found / (1e3 * dt)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer leg vectors")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "modes_bench.json"))
    args = ap.parse_args()
    n = 10 if args.quick else 50
    cores = numba.get_num_threads()
    cache = tempfile.mkdtemp(prefix="modes_bench_")
    geoms = {"paper_table": load_geometry("paper_table"), "generic": generic_geometry(0)}
    res: dict = {"cpu": platform.processor() or platform.machine(), "cores": cores, "leg_vectors": n, "layouts": {}}
    for name, g in geoms.items():
        L = leg_vectors(g, n, 1)
        all_cores = time_modes(g, L, cache)
        numba.set_num_threads(1)
        one = time_modes(g, L, cache)
        numba.set_num_threads(cores)
        base = multistart_newton(g, L, 64, 2)
        res["layouts"][name] = {"all_cores": all_cores, "one_core": one, "multistart_newton": base}
    H.clear_memory_cache()
    g_new = generic_geometry(12345)
    t0 = time.perf_counter()
    st = H.start_system(g_new, cache_dir=tempfile.mkdtemp(prefix="modes_bench_first_"))
    res["first_call_s"] = time.perf_counter() - t0
    res["first_call_start_roots"] = int(st.roots.shape[0])
    res["targets"] = []
    for name, lim in TARGETS_MS.items():
        got = res["layouts"][name]["all_cores"]["median_ms"]
        res["targets"].append({"what": f"{name}: all modes per leg vector, {cores} cores, start cached",
                               "target": lim, "measured": got, "unit": "ms", "met": got <= lim})  # fmt: skip
    res["targets"].append({"what": "first call for a new geometry (start system)", "target": TARGET_FIRST_CALL_S,
                           "measured": res["first_call_s"], "unit": "s", "met": res["first_call_s"] <= TARGET_FIRST_CALL_S})  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    for name, r in res["layouts"].items():
        a, o, b = r["all_cores"], r["one_core"], r["multistart_newton"]
        print(f"{name:12s} paths {a['paths']:3d}  steps/path {a['steps_per_path_mean']:.1f}  failed {a['failed_paths']}  "
              f"median {a['median_ms']:.2f} ms ({cores} cores; tracking {a['tracking_median_ms']:.2f})  "
              f"{o['median_ms']:.2f} ms (1 core)  real modes/ms {a['real_modes_per_ms']:.2f}  "
              f"multi-start Newton ({b['guesses_per_leg_vector']} guesses) {b['real_modes_found_mean']:.2f} of "
              f"{a['real_modes_mean']:.2f} modes, {b['real_modes_per_ms']:.2f} modes/ms")  # fmt: skip
    for t in res["targets"]:
        verdict = "met" if t["met"] else f"MISSED by {t['measured'] / t['target']:.2f}x"
        print(
            f"target {t['what']}: <= {t['target']:g} {t['unit']}; measured {t['measured']:.3g} {t['unit']}: {verdict}"
        )
    print(f"wrote {os.path.relpath(args.out, ROOT)}")


if __name__ == "__main__":
    main()
