#!/usr/bin/env bash
# The whole test suite, as CI runs it: set-up, format, lints, build, tests.
# Everything runs in release mode: the physics tests are heavy, and one profile means one build.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bootstrap.sh
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings
cargo build --release --workspace --bins
cargo test --release --workspace
