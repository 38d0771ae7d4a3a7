"""Build hook of the platoon-bridge package (the metadata is in pyproject.toml).

The gRPC stubs are generated, not checked in: the build compiles the repository's
``proto/platoon/v1/car_following.proto`` (``$PLATOON_PROTO_DIR``, else ``../proto``) into the built
package's ``platoon_bridge/_stubs/`` with the same code the bridge uses at run time
(``platoon_bridge/stubs.py``): Debian's protoc + grpc_python_plugin when on PATH, else the
``grpc_tools`` module. So build from the repository: ``pip install ./sumo_scenarios``.
"""

import importlib.util
import os
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _stubs_module():
    spec = importlib.util.spec_from_file_location("_platoon_stubs", HERE / "platoon_bridge" / "stubs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class BuildPyWithStubs(build_py):
    def run(self):
        super().run()
        out = Path(self.build_lib) / "platoon_bridge" / "_stubs"
        if out.exists():
            shutil.rmtree(out)
        proto = Path(os.environ.get("PLATOON_PROTO_DIR") or HERE.parent / "proto")
        _stubs_module().write_stubs(out, proto)


setup(cmdclass={"build_py": BuildPyWithStubs})
