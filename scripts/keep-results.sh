#!/usr/bin/env bash
# Copies what a study's report is made from, without checkpoints, demonstrations or the policy's
# per-step evaluation series, into a folder meant to be committed:
#
#   bash scripts/keep-results.sh runs/finetune-study docs/results/finetune/runs
#
# For every run folder: config.toml, eval.csv, metrics.csv, training.csv, pretrain_policy.csv, pretrain_critic.csv,
# and the series files of the reference controllers' rounds (Greedy, LUT; one run of a study has
# them), which the case figures draw beside the policy; for the study: study.toml, study_runs.csv.
# A finished run kept this way stays finished: copied back
# (`cp -r docs/results/finetune/runs/. runs/finetune-study/`), `learner study` skips it, because its
# eval.csv holds the last snapshot's round, and `learner report` draws everything but the case
# figures from it (those need a run that kept its last round's series). Runs that have not finished are not copied (they resume from their checkpoints,
# which this does not keep).
#
# One checkpoint is kept: where the study's arms branch from another arm's runs
# (`branch = { from = "ARM", step = N }` in study.toml), each finished run of arm ARM keeps the
# checkpoint a branch starts from (its first at or after step N), without `checkpoints/latest`, so
# that the run still counts as finished and a branch arm not yet run can start from it.
set -euo pipefail
study="${1:?usage: keep-results.sh STUDY_DIR OUT_DIR}"
out="${2:?usage: keep-results.sh STUDY_DIR OUT_DIR}"
total_steps() { sed -n 's/^total_env_steps *= *\([0-9_]*\).*/\1/p' "$1" | tr -d _ | head -1; }
# "ARM STEP" for every `branch = { from = ARM, step = STEP }` of the study's arms (none without).
branch_points() {
  [ -f "$1" ] || return 0
  python3 -c 'import sys, tomllib
arms = tomllib.load(open(sys.argv[1], "rb")).get("study", {}).get("arms", [])
for arm in arms:
    if "branch" in arm:
        print(arm["branch"]["from"], arm["branch"]["step"])' "$1"
}
mkdir -p "$out"
for f in study.toml study_runs.csv; do
  [ -f "$study/$f" ] && cp "$study/$f" "$out/"
done
kept=0
for run in "$study"/*/; do
  run="${run%/}"
  [ -f "$run/config.toml" ] && [ -f "$run/eval.csv" ] || continue
  total="$(total_steps "$run/config.toml")"
  # Finished: a policy row at or past the run's total steps (columns snapshot_step, controller).
  awk -F, -v total="$total" 'NR > 1 && $2 == "policy" && $1 + 0 >= total + 0 { found = 1 } END { exit !found }' \
    "$run/eval.csv" || continue
  name="$(basename "$run")"
  mkdir -p "$out/$name"
  for f in config.toml eval.csv metrics.csv training.csv pretrain_policy.csv pretrain_critic.csv; do
    [ -f "$run/$f" ] && cp "$run/$f" "$out/$name/"
  done
  # The reference controllers' rounds (one run of a study evaluates them, ≈ 0.5 MB each): a run that
  # finishes later, with its own series, can then draw its case figures against them.
  for step in $(awk -F, 'NR > 1 && $2 != "policy" { print $1 }' "$run/eval.csv" | sort -u); do
    series="$run/evaluation/step_$step.series"
    [ -f "$series" ] || continue
    mkdir -p "$out/$name/evaluation"
    cp "$series" "$out/$name/evaluation/"
  done
  # The checkpoint a branch arm starts from (see above).
  while read -r from step; do
    case "$name" in "$from"-*) ;; *) continue ;; esac
    best=""
    for dir in "$run"/checkpoints/step_*/; do
      [ -d "$dir" ] || continue
      at="$(basename "$dir" | sed 's/^step_\([0-9]*\).*/\1/')"
      [ "$at" -ge "$step" ] || continue
      if [ -z "$best" ] || [ "$at" -lt "$(basename "$best" | sed 's/^step_\([0-9]*\).*/\1/')" ]; then
        best="${dir%/}"
      fi
    done
    [ -n "$best" ] || continue
    mkdir -p "$out/$name/checkpoints"
    rm -rf "$out/$name/checkpoints/$(basename "$best")"
    cp -r "$best" "$out/$name/checkpoints/"
  done < <(branch_points "$study/study.toml")
  kept=$((kept + 1))
done
echo "kept $kept finished run(s) of $study in $out"
