#!/usr/bin/env bash
# The main job on the embedded default configuration (learner/../configs/quick.toml): one learner
# and two local actor processes on loopback run the whole pipeline -- expert demonstrations, BC of
# policy and critics, online SAC, snapshots with evaluation against the LUT controller -- into
# runs/quick/. A few minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bootstrap.sh
cargo build --release --bins
if [ -d runs/quick ]; then
  echo "main job: replacing the previous runs/quick/"
  rm -rf runs/quick
fi
target/release/learner train --local-actors 2 --listen 127.0.0.1:0
echo "main job: artefacts in runs/quick/ (config.toml, demos/, pretrain_*.csv, metrics.csv, training.csv, eval.csv, learning_curve.png, checkpoints/)"
