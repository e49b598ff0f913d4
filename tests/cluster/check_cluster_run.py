"""Checks of `make test-cluster`: a run through the Slurm executor against a local run of the same config.

Usage: check_cluster_run.py --local DIR --slurm DIR [--run-name NAME]

1. Both runs executed the same jobs (rule names, from each run's Snakemake log).
2. In the Slurm run, every job of a rule not in `localrules` ("rule X:" rather than "localrule X:" in
   the log) ran as a Slurm job: Snakemake reports its submission with a Slurm job id; the Slurm log of
   that id (.snakemake/slurm_logs/rule_X/.../<id>.log) exists and ran rule X; the Slurm controller
   lists the job as COMPLETED under this run's name; and the rule's own log says "in Slurm job <id>"
   (the line isolator.io.job_logger writes). There is at least one such job, every computing
   stage known here (REMOTE_EXPECTED, where present) is one, and no figure/notebook/report rule is.
3. The results equal those of the local run apart from isolator.compare.VOLATILE (times, provenance).
Exits 1 with one line per failed check.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from isolator.compare import VOLATILE, compare_results

# Computing stages that must run as cluster jobs whenever the workflow has them.
REMOTE_EXPECTED = {
    "stiffness", "ik_verification", "model", "fk_convergence", "fk_timing", "fk_timing_chunk", "singularity",
    "singularity_polynomials", "singularity_surface", "design_sweep", "design_singularity_polynomials",
    "design_singularity_surface", "design_timing_chunk",
}
# Output prefixes of rules that must stay local (as LOCAL_OUTPUT_DIRS in workflow/rules/common.smk).
LOCAL_OUTPUTS = ("results/figures/", "results/notebooks/", "results/report/")

JOB_HEADER = re.compile(r"^(localrule|rule|localcheckpoint|checkpoint) (\w+):\s*$")
SUBMITTED = re.compile(r"Job (\d+) has been submitted with SLURM jobid (\d+) \(log: (.+?)\)\.?\s*$")


@dataclass
class Job:
    rule: str
    local: bool
    jobid: str = ""
    logs: list[str] = field(default_factory=list)
    outputs: list[str] = field(default_factory=list)
    slurm_id: str = ""
    slurm_log: str = ""


def snakemake_log(run: Path) -> str:
    logs = sorted((run / ".snakemake" / "log").glob("*.snakemake.log"), key=lambda p: p.stat().st_mtime)
    if not logs:
        raise SystemExit(f"no Snakemake log in {run}/.snakemake/log")
    return logs[-1].read_text(encoding="utf-8", errors="replace")


def parse_jobs(text: str) -> list[Job]:
    jobs: list[Job] = []
    current: Job | None = None
    for line in text.splitlines():
        m = JOB_HEADER.match(line)
        if m:
            current = Job(rule=m.group(2), local=m.group(1).startswith("local"))
            jobs.append(current)
            continue
        if current is not None and line.startswith("    "):
            key, _, value = line.strip().partition(": ")
            if key == "jobid":
                current.jobid = value.strip()
            elif key == "log":
                current.logs = [v.strip() for v in value.split(",") if v.strip()]
            elif key == "output":
                current.outputs = [v.strip() for v in value.split(",") if v.strip()]
            continue
        current = None
    by_id = {j.jobid: j for j in jobs}
    for line in text.splitlines():
        m = SUBMITTED.search(line)
        if m and m.group(1) in by_id:
            by_id[m.group(1)].slurm_id, by_id[m.group(1)].slurm_log = m.group(2), m.group(3)
    return jobs


def slurm_jobs(run_name: str) -> dict[str, tuple[str, str, str]]:
    """Slurm job id -> (state, job name, comment), from the controller (squeue sees finished jobs too)."""
    out = subprocess.run(
        ["squeue", "--states=all", "--noheader", "--format=%i|%T|%j|%k"],
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    ).stdout
    rows = {}
    for line in out.splitlines():
        parts = line.strip().split("|")
        if len(parts) == 4 and (not run_name or parts[2] == run_name):
            rows[parts[0]] = (parts[1], parts[2], parts[3])
    return rows


def check(local_run: Path, slurm_run: Path, run_name: str) -> list[str]:
    problems: list[str] = []
    local_jobs = parse_jobs(snakemake_log(local_run))
    jobs = parse_jobs(snakemake_log(slurm_run))
    if not jobs:
        return [f"{slurm_run}: no jobs found in the Snakemake log"]
    ran_local, ran_slurm = Counter(j.rule for j in local_jobs), Counter(j.rule for j in jobs)
    if ran_local != ran_slurm:
        problems.append(f"the runs executed different jobs: local {dict(ran_local)} vs Slurm {dict(ran_slurm)}")

    remote = [j for j in jobs if not j.local]
    rules_remote = {j.rule for j in remote}
    if not remote:
        problems.append("no job ran as a Slurm job (every rule is a localrule?)")
    for rule in sorted((REMOTE_EXPECTED & set(ran_slurm)) - rules_remote):
        problems.append(f"rule {rule}: a computing stage, but it ran as a localrule")
    for j in remote:
        if any(o.startswith(LOCAL_OUTPUTS) for o in j.outputs):
            problems.append(f"rule {j.rule}: writes figures/notebooks/report but ran as a Slurm job")

    controller = slurm_jobs(run_name)
    for j in remote:
        where = f"rule {j.rule} (Snakemake job {j.jobid})"
        if not j.slurm_id:
            problems.append(f"{where}: no 'submitted with SLURM jobid' line in the Snakemake log")
            continue
        slurm_log = Path(j.slurm_log)
        if slurm_log.name != f"{j.slurm_id}.log" or not slurm_log.is_file():
            problems.append(f"{where}: Slurm log {slurm_log} missing or not named after job {j.slurm_id}")
        elif f"--allowed-rules {j.rule}" not in slurm_log.read_text(encoding="utf-8", errors="replace"):
            problems.append(f"{where}: Slurm log {slurm_log} does not show rule {j.rule} running")
        state = controller.get(j.slurm_id)
        if state is None:
            problems.append(f"{where}: Slurm job {j.slurm_id} unknown to the controller (run {run_name!r})")
        elif state[0] != "COMPLETED" or not (
            state[2] == f"rule_{j.rule}" or state[2].startswith(f"rule_{j.rule}_wildcards_")
        ):
            problems.append(f"{where}: Slurm job {j.slurm_id} is {state[0]} with comment {state[2]!r}")
        for log in j.logs:
            path = slurm_run / log
            text = path.read_text(encoding="utf-8", errors="replace") if path.is_file() else ""
            if f"in Slurm job {j.slurm_id}" not in text:
                problems.append(f"{where}: its log {log} does not say 'in Slurm job {j.slurm_id}'")
        if not j.logs:
            problems.append(f"{where}: the rule declares no log")

    diffs = compare_results(local_run, slurm_run, volatile=VOLATILE)
    problems += [f"results differ: {d}" for d in diffs]
    if not problems:
        print(
            f"check_cluster_run: {len(remote)} Slurm jobs ({', '.join(sorted(rules_remote))}), "
            f"{len(jobs) - len(remote)} local jobs; results equal to the local run apart from VOLATILE"
        )
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--local", type=Path, required=True, help="run directory of the local run")
    parser.add_argument("--slurm", type=Path, required=True, help="run directory of the Slurm run")
    parser.add_argument("--run-name", default="", help="Slurm job name of the run (the executor's run id)")
    args = parser.parse_args(argv)
    problems = check(args.local.resolve(), args.slurm.resolve(), args.run_name)
    for p in problems:
        print(f"check_cluster_run: FAIL {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
