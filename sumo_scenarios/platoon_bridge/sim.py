"""SUMO behind one interface: libsumo (default, in-process) or TraCI (``--traci``, a sumo child
process). Both expose the same domain modules (``vehicle``, ``simulation``, …); every SUMO
exception is turned into :class:`SumoError`."""

from __future__ import annotations

import contextlib
import inspect
import os
import shutil
from pathlib import Path

from .errors import SumoError

# Flags every run gets: the settings FACTS.md measured (Euler, no teleports, collisions reported
# but not acted on) and no schema look-ups (SUMO_HOME need not be set).
BASE_FLAGS = ["--no-step-log", "true", "--no-warnings", "true", "--duration-log.disable", "true",
              "--xml-validation", "never", "--xml-validation.net", "never",
              "--time-to-teleport", "-1", "--collision.action", "warn",
              "--collision.check-junctions", "true"]


# Flags for a user's scenario: only what changes no behaviour (logging, schema look-ups). The
# user's own options — collision action, teleports, warnings, step length — stand.
NEUTRAL_FLAGS = ["--no-step-log", "true", "--duration-log.disable", "true",
                 "--xml-validation", "never", "--xml-validation.net", "never"]


def sumo_binary(name: str) -> str:
    """The SUMO program ``name`` (``sumo``, ``sumo-gui``): PyPI's when the ``eclipse-sumo``
    package is installed (it matches PyPI's traci and libsumo), else ``$SUMO_HOME/bin``, else
    PATH (Debian's ``/usr/bin/sumo``)."""
    dirs = []
    with contextlib.suppress(ImportError):
        import sumo  # eclipse-sumo from PyPI
        dirs.append(Path(sumo.SUMO_HOME) / "bin")
    if os.environ.get("SUMO_HOME"):
        dirs.append(Path(os.environ["SUMO_HOME"]) / "bin")
    for d in dirs:
        if (d / name).is_file() and os.access(d / name, os.X_OK):
            return str(d / name)
    found = shutil.which(name)
    if found is None:
        raise SumoError(f"`{name}` not found (apt-get install sumo, or pip install eclipse-sumo)")
    return found


class _Counted:
    """A backend module or domain whose function calls are counted in ``counter[0]``
    (``bench``'s calls per vehicle and step)."""

    def __init__(self, target, counter: list[int]):
        self._target, self._counter = target, counter

    def __getattr__(self, name):
        attr = getattr(self._target, name)
        if not inspect.isroutine(attr) and (isinstance(attr, type) or hasattr(attr, "getVersion")
                                            or hasattr(attr, "getIDList")):
            return _Counted(attr, self._counter)   # a domain (vehicle, lane, simulation, …)
        if inspect.isroutine(attr):
            counter = self._counter

            def counted(*args, **kwargs):
                counter[0] += 1
                return attr(*args, **kwargs)
            return counted
        return attr


class Sumo:
    """A running simulation. ``self.t`` is the backend module (``libsumo`` or ``traci``);
    with ``count_calls`` every call through it is counted in ``self.calls``."""

    def __init__(self, args: list[str], use_traci: bool = False, gui: bool = False,
                 base_flags: list[str] = BASE_FLAGS, count_calls: bool = False):
        self.use_traci = use_traci
        cmd = [sumo_binary("sumo-gui" if gui else "sumo"), *base_flags, *args]
        if use_traci:
            import traci
            import traci.exceptions as tex
            self.t = traci
            self.errors = (tex.TraCIException, tex.FatalTraCIError)
        else:
            import libsumo
            self.t = libsumo
            self.errors = (libsumo.TraCIException,)
        self.errors = self.errors + (RuntimeError,)
        self.started = False
        with self.guard("starting SUMO"):
            self.t.start(cmd)
        self.started = True
        with self.guard("getVersion"):
            # (API level, "SUMO 1.15.0"): which SUMO ran, for the outputs.
            self.version = str(self.t.getVersion()[1])
        self._calls = [0]
        if count_calls:
            self.t = _Counted(self.t, self._calls)

    @property
    def calls(self) -> int:
        """Calls made through ``self.t`` since it started (0 unless ``count_calls``)."""
        return self._calls[0]

    @property
    def backend(self) -> str:
        return "traci" if self.use_traci else "libsumo"

    @contextlib.contextmanager
    def guard(self, what: str):
        """Re-raises any SUMO exception inside the block as :class:`SumoError`."""
        try:
            yield
        except SumoError:
            raise
        except self.errors as e:
            raise SumoError(f"{what}: {e}") from None

    def step(self) -> None:
        with self.guard("simulationStep"):
            self._step()

    @property
    def _step(self):
        # libsumo's simulationStep() also collects every subscription result of every domain
        # into a list it returns (TraCI's interface), which the bridge reads once itself: with
        # a subscription per vehicle that doubled the cost of reading them (a 1,667-vehicle
        # city grid: 4.3 s of 33 s). Its plain step does the step alone.
        return getattr(self.t, "_libsumo_step", None) or self.t.simulationStep

    def close(self) -> None:
        if self.started:
            self.started = False
            with contextlib.suppress(Exception):
                self.t.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
