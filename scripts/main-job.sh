#!/usr/bin/env bash
# The main job on the embedded default configuration.
# Today the training pipeline is not written yet: this starts the learner service on loopback,
# queries its status from the actor binary, and stops it.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bootstrap.sh
cargo build --release --bins
echo "main job: the training pipeline is not built yet; showing the learner service and its status."
log=$(mktemp)
target/release/learner serve --listen 127.0.0.1:0 >"$log" &
learner_pid=$!
trap 'kill $learner_pid 2>/dev/null || true; rm -f "$log"' EXIT
for _ in $(seq 100); do grep -q "listening on" "$log" && break; sleep 0.1; done
addr=$(sed -n 's/^listening on //p' "$log")
target/release/actor status --learner "http://$addr"
kill -TERM $learner_pid
wait $learner_pid
