"""Benchmark of the FK solvers: single-pose latency, batch throughput, scipy.optimize.root in the same run.

Writes results/bench/fk_bench.json and prints a table. Run with ``make bench`` (or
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
from scipy.optimize import root

from isolator.fk import timer as T
from isolator.fk.compiled import batch_inputs
from isolator.fk.methods import COMPILED_METHODS, REGISTRY
from isolator.geometry import load_geometry
from isolator.kinematics import leg_lengths
from isolator.model.quadratic import jacobian, quadratic_system, residual
from isolator.quaternion import rotation_from_euler
from isolator.workspace import (
    chunk_rng,
    euler_guess_from_dual_quaternion,
    paper_guesses,
    perturbed_guesses,
    sample_poses,
)

ROOT = Path(__file__).resolve().parents[1]
TARGET_LATENCY_NS = 2000.0
TARGET_SCIPY_FACTOR = 50.0
TARGET_THROUGHPUT = 1_000_000.0
BOX = {"x": [-20, 20], "y": [-20, 20], "z": [90, 110]}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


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
    sc_case, sc_case_conv = scipy_latency(g, Pc, Rc, paper_guesses(1), max(50, n_scipy // 5))
    sc_samp, sc_samp_conv = scipy_latency(g, s.P, s.R, x0, n_scipy)
    rows = []
    for m in COMPILED_METHODS:
        lc, itc, cc, nc = latency(m, case, hz, n_rep=n_lat)
        ls, its, cs, ns = latency(m, sub, hz)
        thr = throughput(m, sample)
        fl = T.flops_per_iteration(m)
        rows.append(
            {
                "method": m,
                "paper_case": {
                    "latency_median_ns": lc, "solves": nc, "iterations": itc, "converged_share": cc,
                    "flops_per_iteration": fl["total"], "flops_per_solve": fl["total"] * itc,
                    "gflops_achieved": fl["total"] * itc / lc, "speedup_vs_scipy_hybr": sc_case / lc,
                },
                "random_sample": {
                    "latency_median_ns": ls, "solves": ns, "iterations_median": its, "converged_share": cs,
                    "throughput_per_second": thr, "batch_poses": int(sample[5].shape[0]),
                    "speedup_vs_scipy_hybr": sc_samp / ls,
                },
                "flops_per_iteration_breakdown": fl,
            }
        )  # fmt: skip
    fastest = max(rows, key=lambda r: r["random_sample"]["throughput_per_second"])
    targets = {}
    for m in ("newton_dq", "broyden"):
        r = next(r for r in rows if r["method"] == m)
        lat = r["paper_case"]["latency_median_ns"]
        targets[f"latency_paper_case_{m}"] = {
            "target_ns": TARGET_LATENCY_NS, "measured_ns": lat, "met": lat <= TARGET_LATENCY_NS,
            "missed_by_factor": max(1.0, lat / TARGET_LATENCY_NS),
        }  # fmt: skip
        f = r["random_sample"]["speedup_vs_scipy_hybr"]
        targets[f"speedup_vs_scipy_{m}"] = {
            "target": TARGET_SCIPY_FACTOR,
            "measured": f,
            "met": f >= TARGET_SCIPY_FACTOR,
        }
    thr = fastest["random_sample"]["throughput_per_second"]
    targets["throughput_fastest"] = {
        "method": fastest["method"], "target_per_second": TARGET_THROUGHPUT, "measured_per_second": thr,
        "met": thr >= TARGET_THROUGHPUT, "missed_by_factor": max(1.0, TARGET_THROUGHPUT / thr),
    }  # fmt: skip
    out = {
        "machine": {
            "cpu_model": cpu_model(), "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "numba_threading_layer": numba.threading_layer(), "tick_hz": hz, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "scipy": scipy.__version__,
            "load_average": os.getloadavg(), "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        },
        "timer_overhead_ns": float(T.timer_overhead_ticks(10_000)) / hz * 1e9,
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
    hdr = f"{'method':14s} {'case ns':>9s} {'its':>4s} {'flop/it':>7s} {'GF/s':>5s} {'sample ns':>9s} {'conv':>5s} {'solves/s':>10s} {'x scipy':>8s}"
    print(hdr)
    for r in rows:
        c, s_ = r["paper_case"], r["random_sample"]
        print(
            f"{r['method']:14s} {c['latency_median_ns']:9.0f} {c['iterations']:4.0f} {c['flops_per_iteration']:7d} "
            f"{c['gflops_achieved']:5.2f} {s_['latency_median_ns']:9.0f} {s_['converged_share']:5.2f} "
            f"{s_['throughput_per_second']:10.3g} {s_['speedup_vs_scipy_hybr']:8.1f}"
        )
    print(
        f"scipy root(hybr): paper case {sc_case:.0f} ns (converged {sc_case_conv:.0%}), sample {sc_samp:.0f} ns (converged {sc_samp_conv:.0%})"
    )
    for k, v in targets.items():
        extra = (
            ""
            if v["met"]
            else "  MISSED"
            + (
                f" by x{v['missed_by_factor']:.2f}"
                if "missed_by_factor" in v
                else f" ({v['measured']:.1f} < {v['target']:.0f})"
            )
        )
        print(f"target {k}: {'met' if v['met'] else 'not met'}{extra}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
