#!/usr/bin/env bash
# The whole test suite, as CI runs it: set-up, format, lints, build, tests.
# Everything runs in release mode: the physics tests are heavy, and one profile means one build.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bootstrap.sh
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
# gRPC for the Python example client (tests/tests/python_client.rs); the stamp makes reruns free.
if [ ! -f .venv/.grpcio-1.85.1 ]; then
  .venv/bin/python -m pip install -q --disable-pip-version-check grpcio==1.85.1 grpcio-tools==1.85.1
  touch .venv/.grpcio-1.85.1
fi
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings
cargo build --release --workspace --bins
cargo test --release --workspace
