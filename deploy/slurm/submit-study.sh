#!/usr/bin/env bash
# A study as a Slurm job array: writes the jobs with `learner study --emit slurm` (one array task
# per level × seed, each with its local actors; see docs/running.md, "Studies as cluster jobs") and submits
# the array and, once every task has succeeded, the report. Run from the folder that holds runs/:
#
#   bash deploy/slurm/submit-study.sh configs/study-small.toml [LOCAL_ACTORS]
#
# A resubmission skips finished runs and resumes interrupted ones.
set -euo pipefail
config="${1:?usage: submit-study.sh CONFIG [LOCAL_ACTORS]}"
actors="${2:-1}"
learner="${LEARNER:-target/release/learner}"
jobs="slurm-jobs/$(basename "$config" .toml)"
"$learner" study --config "$config" --emit slurm "$jobs" --local-actors "$actors"
array="$(sbatch --parsable "$jobs/study.sbatch")"
report="$(sbatch --parsable --dependency="afterok:${array%%;*}" "$jobs/report.sbatch")"
echo "study array job $array, report job $report (jobs in $jobs/)"
