"""Starting a local ``platoon serve`` as a subprocess (tests, ``--spawn-server``).

Readiness is the line ``listening grpc=ADDR metrics=...`` that the server prints on stdout when
it accepts connections: no sleeping, no polling.
"""

from __future__ import annotations

import os
import re
import selectors
import subprocess
import time
from pathlib import Path

from .errors import UsageError
from .resources import checkout

_READY = re.compile(r"^listening grpc=(\S+) metrics=(\S+)")


def find_binary() -> Path:
    """``$PLATOON_BIN``, else ``$CARGO_TARGET_DIR/{release,debug}/platoon``, else
    ``/var/tmp/platoon-target/{release,debug}/platoon``, else ``platoon`` on the PATH."""
    env = os.environ.get("PLATOON_BIN")
    if env:
        p = Path(env)
        if not p.is_file():
            raise UsageError(f"PLATOON_BIN={env}: no such file")
        return p
    roots = [os.environ.get("CARGO_TARGET_DIR"), "/var/tmp/platoon-target"]
    for root in filter(None, roots):
        for profile in ("release", "debug"):
            p = Path(root) / profile / "platoon"
            if p.is_file():
                return p
    for d in os.environ.get("PATH", "").split(os.pathsep):
        p = Path(d) / "platoon"
        if p.is_file() and os.access(p, os.X_OK):
            return p
    raise UsageError("no `platoon` binary found: set PLATOON_BIN, or build it with "
                     "`CARGO_TARGET_DIR=/var/tmp/platoon-target cargo build --release --bin platoon`")


class LocalServer:
    """``with LocalServer(model="int-lstm") as s: s.address``."""

    def __init__(self, model: str = "int-lstm", binary: Path | None = None, extra: list[str] = (),
                 ready_timeout: float = 120.0, cwd: Path | None = None):
        self.binary = Path(binary) if binary else find_binary()
        self.model = model
        self.extra = list(extra)
        self.ready_timeout = ready_timeout
        # In a checkout the repository (relative model paths as in the README); an installed
        # copy runs the server in the caller's working directory.
        self.cwd = cwd or checkout()
        self.proc: subprocess.Popen | None = None
        self.address: str | None = None
        self.stderr_path: Path | None = None

    def start(self) -> "LocalServer":
        cmd = [str(self.binary), "serve", "--listen", "127.0.0.1:0", "--metrics-listen", "off",
               "--model", self.model, *self.extra]
        # The caller's serve settings (PLATOON_LISTEN, PLATOON_TOKEN, …) are not this server's;
        # where the shipped models are (PLATOON_MODELS_DIR, set in the SUMO image) is.
        env = {k: v for k, v in os.environ.items()
               if not k.startswith("PLATOON_") or k == "PLATOON_MODELS_DIR"}
        env.setdefault("PLATOON_LOG", "warn")
        import tempfile
        fd, name = tempfile.mkstemp(prefix="platoon-serve.", suffix=".log")
        self.stderr_path = Path(name)
        self.proc = subprocess.Popen(cmd, cwd=self.cwd, env=env, stdout=subprocess.PIPE,
                                     stderr=fd, text=True)
        os.close(fd)
        sel = selectors.DefaultSelector()
        sel.register(self.proc.stdout, selectors.EVENT_READ)
        deadline = time.monotonic() + self.ready_timeout
        line = ""
        while True:
            left = deadline - time.monotonic()
            if left <= 0 or not sel.select(timeout=left):
                self.stop()
                raise UsageError(f"`{' '.join(cmd)}` printed no `listening` line within "
                                 f"{self.ready_timeout} s; stderr: {self._stderr_tail()}")
            line = self.proc.stdout.readline()
            if not line:
                code = self.proc.wait()
                raise UsageError(f"`{' '.join(cmd)}` exited with {code} before listening: "
                                 f"{self._stderr_tail()}")
            m = _READY.match(line)
            if m:
                self.address = m.group(1)
                break
        sel.close()
        return self

    def _stderr_tail(self) -> str:
        try:
            return self.stderr_path.read_text()[-2000:].strip() or "(empty)"
        except OSError:
            return "(unreadable)"

    def kill(self) -> None:
        """Kills the server at once (SIGKILL): a crash, for fault tests."""
        if self.proc and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc and self.proc.stdout:
            self.proc.stdout.close()
        if self.stderr_path:
            self.stderr_path.unlink(missing_ok=True)
            self.stderr_path = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
