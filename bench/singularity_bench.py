"""Benchmark: grid evaluation of a locus polynomial versus batched numpy.linalg.det (same points, same run).

Usage: .venv/bin/python bench/singularity_bench.py [results/bench/singularity_bench.json]
Needs results/singularity/polynomials_paper_table.json (the singularity stage). Target: >= 2e7 points/s on 2 cores.
"""

import json
import sys
from pathlib import Path

from isolator.io import write_json
from isolator.singular.surface import bench_grid_eval
from isolator.stages.singularity import numeric_geometries

out = Path(sys.argv[1] if len(sys.argv) > 1 else "results/bench/singularity_bench.json")
polys = json.loads(Path("results/singularity/polynomials_paper_table.json").read_text())["polynomials"]
g = numeric_geometries({"geometries": ["paper_table"], "control": {"perturbation_mm": 1, "seed": 0}}, {"variant": "paper_table"})[0]
runs = [
    bench_grid_eval(polys["fig12b_paper_table"], g, {"x": [-150, 150], "y": [-150, 150], "z": [0, 250]}, 160, "position"),
    bench_grid_eval(polys["fig13b_paper_table"], g, {"x": [-0.7, 0.7], "y": [-0.7, 0.7], "z": [-0.7, 0.7]}, 160, "quaternion_vector"),
    bench_grid_eval(polys["fig13b_paper_table"], g, {"x": [-90, 90], "y": [-90, 90], "z": [-90, 90]}, 160, "rotvec_deg"),
]
write_json(out, {"target_points_per_second": 2e7, "runs": runs})
for r in runs:
    print(f"{r['case']} {r['mode']}: poly {r['poly_points_per_second']:.3g} pts/s, numpy det {r['det_points_per_second']:.3g} pts/s, x{r['speedup']:.0f}")
