#!/usr/bin/env bash
# The whole test suite, as CI runs it: set-up, format, lints, build, tests.
# Everything runs in release mode: the physics tests are heavy, and one profile means one build.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/bootstrap.sh
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"
# Python packages for the windfarm_gym tests (tests/tests/python_gym.rs, python_client.rs), pinned;
# the stamps make reruns free.
if [ ! -f .venv/.grpcio-1.85.1 ]; then
  .venv/bin/python -m pip install -q --disable-pip-version-check grpcio==1.85.1 grpcio-tools==1.85.1
  touch .venv/.grpcio-1.85.1
fi
# gymnasium and stable-baselines3 with their dependencies, but on the lean torch of
# scripts/bootstrap.sh (--no-deps keeps pip from replacing it), plus torch's pure-Python imports.
windfarm_gym_stamp=.venv/.windfarm-gym-deps-1
if [ ! -f "$windfarm_gym_stamp" ]; then
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps \
    numpy==2.4.6 gymnasium==1.4.0 farama-notifications==0.0.6 cloudpickle==3.1.3 \
    typing-extensions==4.16.0 stable-baselines3==2.9.2 \
    sympy==1.14.0 mpmath==1.3.0 networkx==3.6.1 jinja2==3.1.6 markupsafe==3.0.4 filelock==4.6.1 \
    fsspec==2026.9.0
  # Python's `import torch` loads libtorch_cuda and its NVIDIA libraries even without a GPU; the
  # lean CPU set-up lacks them. They go into a folder of their own (the tests put it on
  # LD_LIBRARY_PATH), not beside torch, so that learner/build.rs keeps linking the CPU libtorch
  # only. The CUDA set-up has them beside torch already.
  [ "${WINDFARM_TORCH:-cpu}" != cpu ] || .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps \
    --target .venv/torch-cuda-libs \
    nvidia-cublas==13.1.1.3 nvidia-cuda-nvrtc==13.0.88 nvidia-cudnn-cu13==9.20.0.48 \
    nvidia-cufft==12.0.0.61 nvidia-cufile==1.15.1.6 nvidia-curand==10.4.0.35 \
    nvidia-cusparse==12.6.3.3 nvidia-cusparselt-cu13==0.8.1 nvidia-nccl-cu13==2.29.7 \
    nvidia-nvjitlink==13.5.79 nvidia-nvshmem-cu13==3.4.5
  touch "$windfarm_gym_stamp"
fi
# The deployment tests (tests/tests/deploy_*.rs): a Kubernetes schema validator from PyPI, pinned
# with its dependencies (tests/tests/deploy_manifests.rs), and from Debian shellcheck for the
# scripts and slurm-wlm for a real one-node Slurm run (tests/tests/deploy_slurm.rs), installed
# when missing and apt-get can.
k8s_stamp=.venv/.kubernetes-validate-1.37.0
if [ ! -f "$k8s_stamp" ]; then
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps \
    kubernetes-validate==1.37.0 PyYAML==6.0.5 attrs==26.1.0 importlib_resources==7.1.0 \
    jsonschema==4.26.0 jsonschema-specifications==2025.9.1 packaging==26.4 referencing==0.37.0 \
    rpds-py==2026.9.1 typing-extensions==4.16.0
  touch "$k8s_stamp"
fi
if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
  for tool in shellcheck:shellcheck sbatch:slurm-wlm; do
    command -v "${tool%%:*}" >/dev/null && continue
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${tool#*:}" >/dev/null \
      || echo "test.sh: ${tool#*:} could not be installed; its test will say it was skipped" >&2
  done
fi
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings
cargo build --release --workspace --bins
# The tests, then the 10 slowest test binaries (each file of tests/ is one; `unittests` are a crate's
# own), from libtest's "finished in" lines: docs/conventions.md lists them.
test_log="$(mktemp)"
trap 'rm -f "$test_log"' EXIT
set +e
cargo test --release --workspace --no-fail-fast 2>&1 | tee "$test_log"
status=${PIPESTATUS[0]}
set -e
echo "The 10 slowest test binaries (seconds):"
awk '/^ *Running / { sub(/^ *Running /, ""); name = $0 }
     /^ *Doc-tests / { sub(/^ *Doc-tests /, "doc-tests "); name = $0 }
     /^test result:/ && match($0, /finished in [0-9.]+s/) {
       printf "%8.1f  %s\n", substr($0, RSTART + 12, RLENGTH - 13), name }' "$test_log" \
  | sort -rn | head -n 10
exit "$status"
