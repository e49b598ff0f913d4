# Snakemake on a Slurm cluster, through snakemake-executor-plugin-slurm (installed from environment.lock):
#
#   .venv/bin/python -m snakemake --workflow-profile workflow/profiles/slurm
#
# run on a login node, in a clone on a file system the compute nodes share (the jobs run this repository's
# .venv/bin/python). The computing stages become Slurm jobs; the figure, ledger, merge and report rules run
# on the login node (LOCAL_RULES in workflow/rules/common.smk). Site settings, from the environment:
#   SBATCH_PARTITION   partition for every job (unset: the cluster's default partition)
#   SBATCH_ACCOUNT     account to charge (unset: the executor tries to guess it, else submits without)
# e.g.  SBATCH_ACCOUNT=myproj SBATCH_PARTITION=compute .venv/bin/python -m snakemake --workflow-profile workflow/profiles/slurm
# Anything here can also be given on the command line, which wins (e.g. --jobs 200,
# --set-resources singularity:mem_mb=16000, --slurm-status-command sacct, --slurm-qos normal).
executor: slurm
# at most this many Slurm jobs queued or running at once
jobs: 50
# compute nodes may see the files a job wrote a little later than the login node
latency-wait: 60
# show the reason of a failed job and keep going with the independent ones
show-failed-logs: true
keep-going: true
# a job that dies of a node failure or a time limit is tried once more
retries: 1
# Resources of a job whose rule declares none; `runtime` in minutes. A rule's own `threads` and
# `resources:` win, and so does --set-resources RULE:KEY=VALUE.
default-resources:
  mem_mb: 2000
  runtime: 30
  # An empty string means "not set"; these are Python expressions that read the environment.
  slurm_partition: "__import__('os').environ.get('SBATCH_PARTITION', '')"
  slurm_account: "__import__('os').environ.get('SBATCH_ACCOUNT', '')"
# Job status from squeue: works with and without Slurm accounting (sacct needs slurmdbd). squeue sees a
# finished job for MinJobAge seconds (Slurm's default: 300); where MinJobAge is below 3x the first
# status-check delay and sacct exists, the executor switches to sacct by itself.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 20
