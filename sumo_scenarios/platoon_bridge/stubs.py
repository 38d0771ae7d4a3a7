"""The Python gRPC stubs of ``proto/platoon/v1/car_following.proto``.

The stubs are generated, not checked in: ``python3 -m platoon_bridge stubs`` (or the first import
of this module) runs Debian's ``protoc`` with ``grpc_python_plugin`` into
``platoon_bridge/_stubs/`` (git-ignored) and records the SHA-256 of the .proto next to them, so
they are regenerated whenever the contract changes. The one import protoc writes as absolute
(``from platoon.v1 import car_following_pb2``) is rewritten as relative, so that no ``sys.path``
entry is needed. Generation writes a temporary folder and renames it into place.

Environment: ``PLATOON_PROTO_DIR``, the folder holding ``platoon/v1/car_following.proto``
(default ``<repo>/proto``). An installed copy of the package (``pip install ./sumo_scenarios``)
carries the stubs its build generated (``setup.py``); where the .proto is absent, stubs that exist
are used as they are.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

PROTO_REL = "platoon/v1/car_following.proto"
STUBS_DIR = Path(__file__).resolve().parent / "_stubs"


class StubError(Exception):
    """The stubs could not be generated or imported."""


def proto_dir() -> Path:
    env = os.environ.get("PLATOON_PROTO_DIR")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "proto"


def _proto_hash() -> str | None:
    p = proto_dir() / PROTO_REL
    if not p.is_file():
        return None
    return hashlib.sha256(p.read_bytes()).hexdigest()


def up_to_date() -> bool:
    stamp = STUBS_DIR / "SOURCE_SHA256"
    if not (STUBS_DIR / "car_following_pb2.py").is_file() or not stamp.is_file():
        return False
    h = _proto_hash()
    # Without the .proto (an installed copy), stubs that exist are what we have.
    return h is None or stamp.read_text().strip() == h


def _compiler() -> list[str]:
    """The protoc command line that writes Python messages and gRPC stubs: Debian's ``protoc``
    with ``grpc_python_plugin`` when both are on PATH (their output runs on Debian's grpcio 1.51
    and protobuf 3.21 and on PyPI's newest; the newest ``grpcio-tools``' output does not run on
    Debian's), else the ``grpc_tools`` module (PyPI ``grpcio-tools``)."""
    protoc = shutil.which("protoc")
    plugin = shutil.which("grpc_python_plugin")
    if protoc and plugin:
        return [protoc, f"--plugin=protoc-gen-grpc_python={plugin}"]
    if importlib.util.find_spec("grpc_tools") is not None:
        return [sys.executable, "-m", "grpc_tools.protoc"]
    raise StubError("protoc and grpc_python_plugin are needed to generate the gRPC stubs: "
                    "apt-get install protobuf-compiler protobuf-compiler-grpc, or "
                    "pip install grpcio-tools")


def write_stubs(out: Path, proto: Path) -> None:
    """Compiles ``proto/platoon/v1/car_following.proto`` into the folder ``out`` (which must not
    exist): ``car_following_pb2.py``, ``car_following_pb2_grpc.py`` with its import made relative,
    ``__init__.py`` and ``SOURCE_SHA256``. Used at run time (:func:`generate`) and by the package
    build (``setup.py``)."""
    src = proto / PROTO_REL
    if not src.is_file():
        raise StubError(f"{src}: not found (set PLATOON_PROTO_DIR)")
    h = hashlib.sha256(src.read_bytes()).hexdigest()
    out.mkdir(parents=True)
    try:
        subprocess.run([*_compiler(), f"-I{proto}", f"--python_out={out}",
                        f"--grpc_python_out={out}", PROTO_REL],
                       check=True, capture_output=True, text=True)
    except subprocess.CalledProcessError as e:
        raise StubError(f"protoc failed: {e.stderr.strip()}") from e
    gen = out / "platoon" / "v1"
    for name in ("car_following_pb2.py", "car_following_pb2_grpc.py"):
        text = (gen / name).read_text()
        text = text.replace("from platoon.v1 import car_following_pb2",
                            "from . import car_following_pb2")
        (out / name).write_text(text)
    shutil.rmtree(out / "platoon")
    (out / "__init__.py").write_text(
        '"""Generated from proto/platoon/v1/car_following.proto by platoon_bridge.stubs; '
        'do not edit."""\n')
    (out / "SOURCE_SHA256").write_text(h + "\n")


def generate(force: bool = False) -> Path:
    """(Re)generates the stubs if missing or stale; returns their folder. Generation writes a
    temporary folder and renames it into place."""
    if up_to_date() and not force:
        return STUBS_DIR
    if _proto_hash() is None:
        raise StubError(f"{proto_dir() / PROTO_REL}: not found (set PLATOON_PROTO_DIR)")
    tmp = Path(tempfile.mkdtemp(prefix="._stubs.", dir=STUBS_DIR.parent))
    try:
        tmp.rmdir()
        write_stubs(tmp, proto_dir())
        old = None
        if STUBS_DIR.exists():
            old = STUBS_DIR.with_name(f"._stubs.old.{os.getpid()}")
            STUBS_DIR.rename(old)
        tmp.rename(STUBS_DIR)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    importlib.invalidate_caches()
    return STUBS_DIR


def load():
    """``(pb2, pb2_grpc)``, generating the stubs first when needed."""
    generate()
    pb2 = importlib.import_module("platoon_bridge._stubs.car_following_pb2")
    pb2_grpc = importlib.import_module("platoon_bridge._stubs.car_following_pb2_grpc")
    return pb2, pb2_grpc
