"""Packs the repository's gRPC contract (../proto/windfarm/v1/*.proto) into the package, so that an
installed windfarm_gym can generate its stubs at first import without the repository beside it.
Nothing generated is kept in the source tree."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
PROTO_SOURCE = HERE.parent / "proto" / "windfarm" / "v1"


class BuildWithProto(build_py):
    """build_py that also copies the .proto files into windfarm_gym/proto/windfarm/v1/."""

    def run(self) -> None:
        super().run()
        if not PROTO_SOURCE.is_dir():
            raise SystemExit(f"windfarm_gym: {PROTO_SOURCE} is missing; install from the repository")
        target = Path(self.build_lib) / "windfarm_gym" / "proto" / "windfarm" / "v1"
        target.mkdir(parents=True, exist_ok=True)
        for proto in sorted(PROTO_SOURCE.glob("*.proto")):
            shutil.copy2(proto, target / proto.name)


setup(cmdclass={"build_py": BuildWithProto})
