"""The gRPC stubs of the windfarm.v1 contract, generated from its .proto files at first import.

The .proto files come from the installed package (copied in at build time) or, when running from a
checkout, from the repository's proto/ folder. They are compiled with grpc_tools.protoc into a
temporary folder that is removed when the process exits; nothing generated is ever written into the
package or the repository.
"""

from __future__ import annotations

import atexit
import importlib
import shutil
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

# The generated modules are `windfarm.v1.*_pb2`, as the .proto files' own import paths require
# (env.proto imports windfarm/v1/learner.proto).
PROTO_FILES = ("windfarm/v1/learner.proto", "windfarm/v1/env.proto")


class Stubs(NamedTuple):
    """The generated modules: messages and service stubs of both services."""

    env_pb2: ModuleType
    env_grpc: ModuleType
    learner_pb2: ModuleType
    learner_grpc: ModuleType


_lock = threading.Lock()
_stubs: Stubs | None = None


def proto_root() -> Path:
    """The folder holding windfarm/v1/*.proto: inside the package, else the repository's proto/."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "proto", here.parent.parent / "proto"):
        if all((candidate / name).is_file() for name in PROTO_FILES):
            return candidate
    raise ImportError(
        f"windfarm_gym: no {PROTO_FILES[0]} in {here / 'proto'} or {here.parent.parent / 'proto'}; "
        "install the package with `pip install ./python` from the repository"
    )


def load() -> Stubs:
    """The stubs, compiling them on the first call of the process."""
    global _stubs
    with _lock:
        if _stubs is None:
            _stubs = _compile(proto_root())
        return _stubs


def _compile(root: Path) -> Stubs:
    from grpc_tools import protoc

    out_dir = tempfile.mkdtemp(prefix="windfarm-gym-stubs-")
    atexit.register(shutil.rmtree, out_dir, ignore_errors=True)
    well_known = Path(protoc.__file__).parent / "_proto"
    status = protoc.main(
        [
            "grpc_tools.protoc",
            f"-I{root}",
            f"-I{well_known}",
            f"--python_out={out_dir}",
            f"--grpc_python_out={out_dir}",
            *(str(root / name) for name in PROTO_FILES),
        ]
    )
    if status != 0:
        raise ImportError(f"windfarm_gym: protoc could not compile the contract in {root}")
    sys.path.insert(0, out_dir)
    package = "windfarm.v1"
    return Stubs(
        env_pb2=importlib.import_module(f"{package}.env_pb2"),
        env_grpc=importlib.import_module(f"{package}.env_pb2_grpc"),
        learner_pb2=importlib.import_module(f"{package}.learner_pb2"),
        learner_grpc=importlib.import_module(f"{package}.learner_pb2_grpc"),
    )
