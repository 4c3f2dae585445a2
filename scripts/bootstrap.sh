#!/usr/bin/env bash
# Idempotent set-up for building the learner against libtorch (tch 0.26 expects PyTorch 2.13.0).
#
# Source it (`. scripts/bootstrap.sh`) so that LIBTORCH is exported into the calling shell.
# It installs PyTorch from PyPI into `.venv/` at the repository root and downloads nothing else.
#
#   WINDFARM_TORCH=cpu   (default) lean set-up: torch without its dependencies plus the two CUDA
#                        runtime libraries that libtorch_cpu.so links against (about 1.2 GB).
#   WINDFARM_TORCH=cuda  full GPU set-up: `pip install torch==2.13.0` with all NVIDIA wheels (4.7 GB).
#
# A second run with everything present returns in well under a second.

windfarm_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
windfarm_venv="$windfarm_root/.venv"
windfarm_flavour="${WINDFARM_TORCH:-cpu}"
windfarm_stamp="$windfarm_venv/.torch-2.13.0-$windfarm_flavour"

if [ ! -f "$windfarm_stamp" ]; then
  echo "bootstrap: installing PyTorch 2.13.0 ($windfarm_flavour) into $windfarm_venv" >&2
  [ -x "$windfarm_venv/bin/python" ] || python3 -m venv "$windfarm_venv"
  case "$windfarm_flavour" in
    cpu)
      "$windfarm_venv/bin/python" -m pip install -q --disable-pip-version-check --no-deps \
        torch==2.13.0 nvidia-cuda-runtime==13.0.96 nvidia-cuda-cupti==13.0.85 ;;
    cuda)
      "$windfarm_venv/bin/python" -m pip install -q --disable-pip-version-check torch==2.13.0 ;;
    *)
      echo "bootstrap: WINDFARM_TORCH must be 'cpu' or 'cuda', not '$windfarm_flavour'" >&2
      return 2 2>/dev/null || exit 2 ;;
  esac
  touch "$windfarm_stamp"
fi

windfarm_site="$("$windfarm_venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
export LIBTORCH="$windfarm_site/torch"
unset LIBTORCH_USE_PYTORCH
