"""Benchmark of the FK solvers: single-pose latency, batch throughput, scipy.optimize.root in the same run.

Writes results/bench/fk_bench.json and prints a table and each target of issue 15 (met / missed by). Run with ``make bench`` (or
``.venv/bin/python bench/fk_bench.py [--quick]``). Times are of the untraced compiled driver of
:mod:`isolator.fk.compiled` (timed by :mod:`isolator.fk.timer`) on precomputed inputs (``Q, C`` / ``a, b, l`` and the guess), measured with the
time-stamp counter inside the compiled loop; scipy is timed from Python around ``root(...)`` with
the same residual and Jacobian (NumPy) it is given in the fk_convergence stage.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np
import scipy
import yaml
from scipy.optimize import root

from isolator.fk import timer as T
from isolator.fk.compiled import batch_inputs
from isolator.fk.methods import COMPILED_METHODS, REGISTRY
from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system, residual
from isolator.quaternion import rotation_from_euler
from isolator.report.provenance import cpu_info
from isolator.workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    lissajous_path,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)

ROOT = Path(__file__).resolve().parents[1]
#: Targets of issue 15 (benchmark, same machine, same run).
TARGET_LATENCY_NS = {"newton_dq": 800.0, "newton_euler": 600.0}
TARGET_SCIPY_FACTOR = 100.0
TARGET_THROUGHPUT = 3_000_000.0
TARGET_API_US = 20.0
TARGET_TRACKING_UPDATES = 3.0
_WS = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
#: The timing study's workspace and tracking path (config/config.yaml), so bench and stage time the same poses.
BOX = _WS["workspace"]["position_box"]
ORIENTATION_DEG = float(_WS["workspace"]["orientation_bound_deg"])
TRACKING_FILL = float(_WS["timing"]["tracking"]["fill"])
#: Why a target is missed (printed and written beside it).
MISS_REASONS = {
    "latency_paper_case_newton_euler": "each update is one dependent chain (rotation, leg rows, 3x3 Schur solve, "
    "T^-1) with six libm sin/cos calls on it (an inline fdlibm-polynomial sincos, tried, gained only a few "
    "per cent and was not kept); fewer updates would close it",
    "latency": "each update is one dependent chain (leg vectors, rotated rows, 3x3 Schur solve, back-rotation): "
    "a single solve is latency-bound, so fewer updates (tracking) rather than fewer flops is the lever",
    "speedup": "follows from the kernel latency and scipy's own per-call cost on this machine",
    "throughput": "two cores at the single-solve latency; vectorising across poses (8 poses per AVX-512 "
    "lane set) is the remaining lever",
    # the reasons state causes only; every number printed beside them is measured in this run
    "api": "the call is one compiled solve plus one compiled Kantorovich certificate plus Python work (argument "
    "checks, FKResult/Certificate objects)",
    "tracking": "the path passes near a singular pose of the paper's layout, where newton_euler's step can jump to "
    "another assembly mode and stay on that branch (see off_path_share)",
}


@numba.njit(cache=True, fastmath={"contract"})
def fma_loop(n, x):  # type: ignore[no-untyped-def]
    """12 independent dependent chains of ``a = a * b + c`` (one FMA = 2 flops each), ``n`` rounds."""
    b, c = 0.9999999, 1e-7
    a0, a1, a2, a3, a4, a5 = x, x + 1, x + 2, x + 3, x + 4, x + 5
    a6, a7, a8, a9, a10, a11 = x + 6, x + 7, x + 8, x + 9, x + 10, x + 11
    for _ in range(n):
        a0 = a0 * b + c
        a1 = a1 * b + c
        a2 = a2 * b + c
        a3 = a3 * b + c
        a4 = a4 * b + c
        a5 = a5 * b + c
        a6 = a6 * b + c
        a7 = a7 * b + c
        a8 = a8 * b + c
        a9 = a9 * b + c
        a10 = a10 * b + c
        a11 = a11 * b + c
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7 + a8 + a9 + a10 + a11


def fma_peak_gflops(n: int = 20_000_000) -> dict[str, float]:
    """Measured scalar FMA throughput of one core (GFLOP/s, 24 flops per round), best of 5.

    The loop compiles to 12 scalar ``vfmadd...sd`` per round (checked with ``inspect_asm``): two FMA ports
    give 4 flops per core cycle, so this is the scalar peak at the core's actual (turbo) clock."""
    fma_loop(10, 1.0)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        fma_loop(n, 1.0)
        best = min(best, time.perf_counter() - t0)
    return {"gflops": 24.0 * n / best / 1e9, "rounds": n}


def api_call_us(g, lengths, method, n=2000):
    """Median over 5 repeats of the wall time per ``forward_kinematics(..., backend="numba")`` call (trace=False), us."""
    from isolator import forward_kinematics

    forward_kinematics(g, lengths, method=method, backend="numba")
    reps = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            forward_kinematics(g, lengths, method=method, backend="numba")
        reps.append((time.perf_counter() - t0) / n * 1e6)
    return float(np.median(reps))


def tracking(g, method):
    """Warm-started FK along :func:`lissajous`: updates per solve, time per solve (API and compiled loop only)."""
    from isolator import forward_kinematics_batch
    from isolator.fk.compiled import solve_sequence
    from isolator.quaternion import dual_quaternion_from_pose

    P, R = lissajous_path(BOX, ORIENTATION_DEG, n=1000, rate_hz=1000.0, fill=TRACKING_FILL)
    L = leg_lengths(g, P, R)
    x_start = dual_quaternion_from_pose(P[0], R[0])  # a controller knows where it starts
    res = forward_kinematics_batch(g, L, x_start, method=method, warm_start="previous")
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        forward_kinematics_batch(g, L, x_start, method=method, warm_start="previous")
        best = min(best, time.perf_counter() - t0)
    Q, _ = quadratic_system(g, L[0])
    Qc, Cs, a, b, Lc = batch_inputs(Q, g.a, g.b, L)
    X0 = np.broadcast_to(x_start, (len(L), 8)).copy()
    if REGISTRY[method].unknowns == "euler":
        X0 = np.ascontiguousarray(euler_guess_from_dual_quaternion(X0))
    out, it, st, rr = np.empty_like(X0), np.zeros(len(L), np.int64), np.zeros(len(L), np.int64), np.zeros(len(L))
    args = (T.METHOD_CODES[method], Qc, Cs, a, b, Lc, X0, 1e-4, 100, 1e6, 1, 1e-12, out, it, st, rr)
    solve_sequence(*args)
    kern = np.inf
    for _ in range(20):
        t0 = time.perf_counter()
        solve_sequence(*args)
        kern = min(kern, time.perf_counter() - t0)
    dp = np.linalg.norm(res.P - P, axis=1)
    return {
        "poses": len(L), "rate_hz": 1000.0, "converged_share": float(res.converged.mean()),
        "certified_share": float(res.certified.mean()), "updates_mean": float(res.iterations[1:].mean()),
        "updates_max": int(res.iterations[1:].max()), "updates_first_pose": int(res.iterations[0]),
        "api_us_per_solve": best / len(L) * 1e6, "kernel_ns_per_solve": kern / len(L) * 1e9,
        "max_position_error_mm": float(dp.max()),
        "first_pose_off_path": int(np.argmax(dp > 1e-3)) if np.any(dp > 1e-3) else -1,
        "off_path_share": float(np.mean(dp > 1e-3)),
    }  # fmt: skip


def api_batch(g, L, x0, method):
    """``forward_kinematics_batch`` on all cores, verification and certificate included: solves/s."""
    from isolator import forward_kinematics_batch

    forward_kinematics_batch(g, L[:16], x0[:16], method=method)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        forward_kinematics_batch(g, L, x0, method=method)
        best = min(best, time.perf_counter() - t0)
    return L.shape[0] / best


def problem(g, P, R, x0):
    L = leg_lengths(g, P, R)
    Q, _ = quadratic_system(g, L[0])
    return (*batch_inputs(Q, g.a, g.b, L), x0)


def latency(method, prob, hz, n_rep=1):
    Q, Cs, a, b, L, x0 = prob
    X0 = euler_guess_from_dual_quaternion(x0) if REGISTRY[method].unknowns == "euler" else x0
    if n_rep > 1:
        Cs, L, X0 = (np.repeat(v, n_rep, axis=0) for v in (Cs, L, X0))
    r = T.run_method(method, Q, Cs, a, b, L, X0, 1e-4, 100, warmup=1, repeats=1)
    t = r["ticks"] / hz * 1e9
    conv = float(np.mean(r["status"] == 0))
    return float(np.median(t)), float(np.median(r["iterations"])), conv, t.size


def fallback_share(method, prob):
    """Share of Newton steps whose 6 x 6 solve took the pivoted Gauss fallback (:data:`isolator.fk.kernels.SCHUR_MIN_RATIO`)."""
    from isolator.fk.compiled import WORK_SIZE, solve_one

    Q, Cs, a, b, L, x0 = prob
    X0 = euler_guess_from_dual_quaternion(x0) if REGISTRY[method].unknowns == "euler" else x0
    X0 = np.ascontiguousarray(X0)
    out, work, fb, steps = np.empty(X0.shape[1]), np.empty(WORK_SIZE), 0.0, 0
    for p in range(X0.shape[0]):
        it, _, _ = solve_one(T.METHOD_CODES[method], Q, Cs[p], a, b, L[p], X0[p], 1e-4, 100, 1e6, out, work)
        fb, steps = fb + work[-1], steps + it
    return fb / max(steps, 1)


def throughput(method, prob, reps=3):
    Q, Cs, a, b, L, x0 = prob
    X0 = euler_guess_from_dual_quaternion(x0) if REGISTRY[method].unknowns == "euler" else x0
    T.run_method(method, Q, Cs[:16], a, b, L[:16], X0[:16], 1e-4, 100, timed=False)
    best = np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        T.run_method(method, Q, Cs, a, b, L, X0, 1e-4, 100, timed=False)
        best = min(best, time.perf_counter() - t0)
    return X0.shape[0] / best


def scipy_latency(g, P, R, x0, n):
    L = leg_lengths(g, P, R)
    times, conv = [], 0
    for p in range(n):
        Q, C = quadratic_system(g, L[p % len(L)])
        z0 = x0[p % len(x0)]
        t0 = time.perf_counter_ns()
        sol = root(lambda z, Q=Q, C=C: residual(Q, C, z), z0, jac=lambda z, Q=Q: jacobian(Q, z), method="hybr")
        times.append(time.perf_counter_ns() - t0)
        conv += bool(np.max(np.abs(residual(Q, C, sol.x))) <= 1e-4)
    return float(np.median(times)), conv / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke test, not a benchmark)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "fk_bench.json"))
    args = ap.parse_args()
    n_lat = 2_000 if args.quick else 20_000
    n_batch = 20_000 if args.quick else 200_000
    n_scipy = 100 if args.quick else 1_000
    g = load_geometry("paper_table")
    T.warm_up(parallel=True)
    hz = T.tick_frequency_hz()
    # the paper's test case from the paper's guess (Sec. 4.3)
    Pc = np.array([[5.0, 15.0, 100.0]])
    Rc = rotation_from_euler(np.array([8.0, -5.0, 10.0]), degrees=True)[None]
    case = problem(g, Pc, Rc, paper_guesses(1))
    # the random sample: poses in the working range, guesses 5 mm / 5 deg from the truth
    s = sample_poses(g, n_batch, chunk_rng(2023, 0, 1), BOX, 12)
    x0 = perturbed_guesses(s.P, s.R, np.random.default_rng(1), 5.0, 5.0)[0]
    sample = problem(g, s.P, s.R, x0)
    sub = problem(g, s.P[:n_lat], s.R[:n_lat], x0[:n_lat])
    peak = fma_peak_gflops(2_000_000 if args.quick else 20_000_000)
    sc_case, sc_case_conv = scipy_latency(g, Pc, Rc, paper_guesses(1), max(50, n_scipy // 5))
    sc_samp, sc_samp_conv = scipy_latency(g, s.P, s.R, x0, n_scipy)
    rows = []
    for m in COMPILED_METHODS:
        lc, itc, cc, nc = latency(m, case, hz, n_rep=n_lat)
        ls, its, cs, ns = latency(m, sub, hz)
        thr = throughput(m, sample)
        fl = T.flops_per_iteration(m)
        api = api_call_us(g, case[4][0], m, n=200 if args.quick else 2000)
        api_thr = api_batch(g, sample[4], x0, m)
        trk = tracking(g, m)
        rows.append(
            {
                "method": m,
                "paper_case": {
                    "latency_median_ns": lc, "solves": nc, "iterations": itc, "converged_share": cc,
                    "flops_per_iteration": fl["total"], "flops_per_solve": fl["total"] * itc,
                    "gflops_achieved": fl["total"] * itc / lc, "speedup_vs_scipy_hybr": sc_case / lc,
                    "share_of_scalar_fma_peak": fl["total"] * itc / lc / peak["gflops"],  # > 1: SIMD leg loops
                },
                "api_single_call_us": api,
                "api_batch_per_second": api_thr,
                "tracking": trk,
                "random_sample": {
                    "latency_median_ns": ls, "solves": ns, "iterations_median": its, "converged_share": cs,
                    "throughput_per_second": thr, "batch_poses": int(sample[5].shape[0]),
                    "speedup_vs_scipy_hybr": sc_samp / ls,
                    "gauss_fallback_share_of_steps": fallback_share(m, sub) if m.startswith("newton") else None,
                },
                "flops_per_iteration_breakdown": fl,
            }
        )  # fmt: skip
    for r in rows:  # a converged answer on another assembly mode is not tracking
        t_ = r["tracking"]
        if t_["off_path_share"] > 0:
            print(f"tracking {r['method']}: {t_['off_path_share']:.1%} of the answers off the path, not converged or "
                  f"on another assembly mode, from pose {t_['first_pose_off_path']}")  # fmt: skip
    fastest = max(rows, key=lambda r: r["random_sample"]["throughput_per_second"])
    targets = {}

    def target(name, measured, goal, lower_is_better, unit, **extra):
        met = measured <= goal if lower_is_better else measured >= goal
        factor = measured / goal if lower_is_better else goal / measured
        targets[name] = {"target": goal, "measured": measured, "unit": unit, "met": bool(met),
                         "missed_by_factor": max(1.0, factor), **extra}  # fmt: skip

    for m, goal in TARGET_LATENCY_NS.items():
        r = next(r for r in rows if r["method"] == m)
        target(f"latency_paper_case_{m}", r["paper_case"]["latency_median_ns"], goal, True, "ns")
        target(f"speedup_vs_scipy_sample_{m}", r["random_sample"]["speedup_vs_scipy_hybr"], TARGET_SCIPY_FACTOR,
               False, "x", note="scipy hybr converges on 0% of the paper case; the random sample is the fair ratio")  # fmt: skip
        target(f"api_single_call_{m}", r["api_single_call_us"], TARGET_API_US, True, "us")
        target(f"tracking_updates_{m}", r["tracking"]["updates_mean"], TARGET_TRACKING_UPDATES, True, "updates")
    target("throughput_fastest", fastest["random_sample"]["throughput_per_second"], TARGET_THROUGHPUT, False,
           "solves/s", method=fastest["method"])  # fmt: skip
    for name, v in targets.items():
        if not v["met"]:
            v["note"] = next(text for key, text in MISS_REASONS.items() if name.startswith(key))  # most specific first
    out = {
        "machine": {
            "cpu_model": cpu_info()["model"], "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "numba_threading_layer": numba.threading_layer(), "tick_hz": hz, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "scipy": scipy.__version__,
            "load_average": os.getloadavg(), "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        },
        "timer_overhead_ns": float(T.timer_overhead_ticks(10_000)) / hz * 1e9,
        "scalar_fma_peak": peak,
        "scipy_hybr": {
            "paper_case_latency_median_ns": sc_case, "paper_case_converged_share": sc_case_conv,
            "random_sample_latency_median_ns": sc_samp, "random_sample_converged_share": sc_samp_conv,
            "solves": n_scipy,
        },
        "solvers": rows,
        "targets": targets,
        "quick": bool(args.quick),
    }  # fmt: skip
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2, sort_keys=True, default=float) + "\n")
    print(f"machine: {out['machine']['cpu_model']}, {out['machine']['cores']} cores, load {os.getloadavg()[0]:.2f}")
    print(f"scalar FMA peak (measured, one core): {peak['gflops']:.2f} GFLOP/s (a %peak above 100: SIMD leg loops)")
    hdr = (f"{'method':14s} {'case ns':>9s} {'its':>4s} {'flop/it':>7s} {'GF/s':>5s} {'%peak':>5s} {'sample ns':>9s} "
           f"{'conv':>5s} {'solves/s':>10s} {'x scipy':>8s} {'API us':>7s} {'API/s':>9s} {'trk upd':>7s} {'trk ns':>7s}")  # fmt: skip
    print(hdr)
    for r in rows:
        c, s_, t_ = r["paper_case"], r["random_sample"], r["tracking"]
        print(
            f"{r['method']:14s} {c['latency_median_ns']:9.0f} {c['iterations']:4.0f} {c['flops_per_iteration']:7d} "
            f"{c['gflops_achieved']:5.2f} {100 * c['share_of_scalar_fma_peak']:5.1f} {s_['latency_median_ns']:9.0f} "
            f"{s_['converged_share']:5.2f} {s_['throughput_per_second']:10.3g} {s_['speedup_vs_scipy_hybr']:8.1f} "
            f"{r['api_single_call_us']:7.1f} {r['api_batch_per_second']:9.3g} {t_['updates_mean']:7.2f} "
            f"{t_['kernel_ns_per_solve']:7.0f}"
        )
    print(
        f"scipy root(hybr): paper case {sc_case:.0f} ns (converged {sc_case_conv:.0%}), sample {sc_samp:.0f} ns (converged {sc_samp_conv:.0%})"
    )
    for k, v in targets.items():
        verdict = "met" if v["met"] else f"MISSED by x{v['missed_by_factor']:.2f} ({v['note']})"
        print(f"target {k}: {v['measured']:.4g} {v['unit']} vs {v['target']:.4g}: {verdict}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
