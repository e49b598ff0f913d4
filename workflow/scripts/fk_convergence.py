"""Snakemake entry point of the FK convergence stage (Sec. 4.3-4.4, Eqs. 32-40, Figs. 9-11)."""

from pathlib import Path

from isolator.io import job_logger, write_csv
from isolator.ledger import load_registry, write_verdicts
from isolator.solvers import convergence_study

sm = snakemake  # noqa: F821  (injected by Snakemake)
log = job_logger(sm.log[0], "fk_convergence")
methods = tuple(sm.params.methods)
out = convergence_study(
    sm.params.geometry,
    sm.params.test_pose,
    sm.params.initial_guess,
    float(sm.params.tolerance),
    int(sm.params.max_iter),
    load_registry(sm.input.registry),
    methods=methods,
    artefact_dir=str(Path(sm.output.convergence).parent),
)
for path in sm.output.traces:
    method = Path(path).stem.removeprefix("trace_")
    write_csv(path, out["traces"][method])
write_csv(sm.output.convergence, out["convergence"])
write_csv(sm.output.operations, out["operations"])
write_csv(sm.output.eq40_checks, out["eq40_checks"])
write_verdicts(sm.output.verdicts, out["verdicts"])
for row in out["convergence"].itertuples():
    log.info(
        "%s: converged=%s iterations=%d max|f|=%.3g", row.method, row.converged, row.iterations, row.final_residual
    )
for v in out["verdicts"]:
    log.info("%s: %s", v.id, v.verdict)
