"""Outputs are written whole or not at all: a temporary file in the same folder, then rename."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomically(path: Path, fill, binary: bool = False) -> None:
    """Calls ``fill(f)`` on a temporary file next to ``path`` (text, or bytes with ``binary``)
    and renames it into place."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.{os.getpid()}")
    try:
        if binary:
            f = open(tmp, "wb")
        else:
            f = open(tmp, "w", encoding="utf-8", newline="\n")
        with f:
            fill(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes_atomically(path: Path, data: bytes) -> None:
    write_atomically(path, lambda f: f.write(data), binary=True)
