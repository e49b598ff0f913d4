"""Snakemake entry point of the FK convergence stage (Sec. 4.3-4.4, Eqs. 32-40, Figs. 9-11)."""

from pathlib import Path

from isolator.io import job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.stages import fk_convergence

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_convergence")
p = sm.params
out = fk_convergence.run(
    p.geometry, p.test_pose, p.initial_guess, p.tolerance, p.max_iter, load_registry(sm.input.registry),
    methods=tuple(p.methods), artefact_dir=str(Path(sm.output.convergence).parent),
)  # fmt: skip
for path in sm.output.traces:
    write_csv(path, out["traces"][Path(path).stem.removeprefix("trace_")])
for key in ("convergence", "operations", "eq40_checks", "certificates"):
    write_csv(getattr(sm.output, key), out[key])
write_verdicts(sm.output.verdicts, out["verdicts"])
for row in out["convergence"].itertuples():
    log.info(
        "%s: converged=%s iterations=%d max|f|=%.3g", row.method, row.converged, row.iterations, row.final_residual
    )
for v in out["verdicts"]:
    log.info("%s: %s", v.id, v.verdict)
