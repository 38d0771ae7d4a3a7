"""The bridge's loop in compiled code (``observe.cpp``): for a libsumo run, one call per
simulation step reads SUMO, measures the step and — with a server driving — decides who drives
each driven vehicle and builds the request, serialized as the server's protobuf message; a
second call reads the server's serialized answer and applies it (the gRPC call between passes
both through as bytes: no Python object per vehicle). The same
as the Python loop of :func:`platoon_bridge.sumo_rules._run`, which stays the reference
(``--traci``, ``--observer python``): ``tests/sumo/test_sumo_rules.py`` (``CompiledObserver``)
holds both to the same summary, SUMO alone and with a server driving.

The module is compiled on first use with the C++ compiler (``$CXX``, else ``g++``) against
the libsumo headers of the SUMO that runs (Debian's ``/usr/include/libsumo``, package
``sumo``; see :func:`_include_dir`) and linked against the ``_libsumo`` extension module Python
has loaded, so its libsumo calls act on the same simulation. The shared object is cached under
``$PLATOON_BRIDGE_CACHE`` (default ``$XDG_CACHE_HOME/platoon-bridge``, else
``~/.cache/platoon-bridge``), keyed by the SHA-256 of the source and of the ``_libsumo``
module's path, size and modification time and the headers' folder: a new SUMO or a changed
source builds anew (the SUMO image builds it at image build time: no compiler at run time).
PyPI's SUMO (``eclipse-sumo`` and ``libsumo`` of one version) works too, with the headers
``eclipse-sumo`` carries.
Without a compiler or the headers the Python loop runs, and the summary says which loop ran
(``observer``) and why.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "observe.cpp"
DEFAULT_INCLUDE = Path("/usr/include")


class Unavailable(Exception):
    """The compiled observer cannot be built or loaded here (the message says why)."""


def cache_dir() -> Path:
    env = os.environ.get("PLATOON_BRIDGE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "platoon-bridge"


def _libsumo_module() -> Path:
    try:
        from libsumo import _libsumo
    except ImportError as e:
        raise Unavailable(f"libsumo's extension module is not importable: {e}") from None
    path = getattr(_libsumo, "__file__", None)
    if not path or not Path(path).is_file():
        raise Unavailable("libsumo's extension module has no file to link against")
    return Path(path)


def _include_dir(module: Path) -> Path:
    """The libsumo C++ headers of the SUMO whose ``_libsumo`` module is ``module``:
    ``$PLATOON_LIBSUMO_INCLUDE``; Debian's ``/usr/include`` for Debian's module; the ``include``
    folder of PyPI's ``eclipse-sumo`` when the module is PyPI's ``libsumo`` of the same version.
    Headers of one SUMO against another's module would compile and misbehave."""
    env = os.environ.get("PLATOON_LIBSUMO_INCLUDE")
    if env:
        inc = Path(env)
    elif str(module).startswith("/usr/lib/"):
        inc = DEFAULT_INCLUDE
    else:
        inc = _pypi_include(module)
    if not (inc / "libsumo" / "Vehicle.h").is_file():
        raise Unavailable(f"{inc / 'libsumo'}: no libsumo C++ headers (Debian's `sumo` package "
                          f"ships them; set PLATOON_LIBSUMO_INCLUDE for another SUMO)")
    return inc


def _pypi_include(module: Path) -> Path:
    from importlib import metadata
    try:
        import sumo  # eclipse-sumo from PyPI: SUMO itself, with its headers
        versions = {metadata.version("eclipse-sumo"), metadata.version("libsumo")}
    except (ImportError, metadata.PackageNotFoundError):
        raise Unavailable(f"libsumo is {module}, not Debian's, and no eclipse-sumo package "
                          f"carries its headers: set PLATOON_LIBSUMO_INCLUDE") from None
    if len(versions) != 1:
        raise Unavailable(f"eclipse-sumo and libsumo differ in version ({', '.join(sorted(versions))}): "
                          f"their headers do not describe that module")
    return Path(sumo.SUMO_HOME) / "include"


def build() -> Path:
    """The compiled observer's shared object, built if missing from the cache (atomically: a
    temporary file renamed into place)."""
    module = _libsumo_module()
    inc = _include_dir(module)
    st = module.stat()
    key = hashlib.sha256()
    key.update(SOURCE.read_bytes())
    key.update(f"{module}\0{st.st_size}\0{st.st_mtime_ns}\0{inc}".encode())
    out = cache_dir() / f"observe-{key.hexdigest()[:16]}.so"
    if out.is_file():
        return out
    cxx = os.environ.get("CXX") or "g++"
    cxx_path = shutil.which(cxx)
    if cxx_path is None:
        raise Unavailable(f"no C++ compiler `{cxx}` to build {SOURCE.name} "
                          f"(apt-get install g++, or set CXX)")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".observe.", suffix=".so", dir=out.parent)
    except OSError as e:
        raise Unavailable(f"the cache {out.parent} is not writable ({e}): set "
                          f"PLATOON_BRIDGE_CACHE to a folder that is") from None
    os.close(fd)
    try:
        # The module is named by its full path (it has no SONAME), so the dynamic loader binds
        # this object to the copy Python has already loaded.
        cmd = [cxx_path, "-O2", "-std=c++17", "-shared", "-fPIC", f"-I{inc}", "-o", tmp,
               str(SOURCE), str(module)]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as e:
            raise Unavailable(f"{cxx_path} could not run: {e}") from None
        if p.returncode != 0:
            raise Unavailable(f"compiling {SOURCE.name} failed: {' '.join(cmd)}\n"
                              f"{p.stderr.strip()[-2000:]}")
        os.chmod(tmp, 0o644)   # mkstemp's 0600 would keep it from other users (the image's)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


_LIB: ctypes.CDLL | None = None


def load() -> ctypes.CDLL:
    """The loaded library (built first when needed); :class:`Unavailable` when it cannot be."""
    global _LIB
    if _LIB is not None:
        return _LIB
    path = build()
    try:
        lib = ctypes.CDLL(str(path))
    except OSError as e:
        raise Unavailable(f"{path}: cannot be loaded: {e}") from None
    for name in ("obs_new", "obs_step", "obs_results"):
        if not hasattr(lib, name):
            raise Unavailable(f"{path}: no {name}: not the observer")
    c_double, c_int, c_ll, c_char_p, c_void_p = (ctypes.c_double, ctypes.c_int, ctypes.c_longlong,
                                                 ctypes.c_char_p, ctypes.c_void_p)
    lib.obs_new.restype = c_void_p
    lib.obs_new.argtypes = [c_int, c_int, c_int, c_double, c_double, c_double, c_double,
                            c_double, c_double, c_int, c_char_p, c_ll, c_char_p, c_ll, c_char_p,
                            c_ll, ctypes.POINTER(c_double), c_double]
    lib.obs_free.argtypes = [c_void_p]
    lib.obs_step.restype = c_int
    lib.obs_step.argtypes = [c_void_p]
    for name in ("obs_take_events", "obs_error", "obs_results"):
        getattr(lib, name).restype = c_char_p
        getattr(lib, name).argtypes = [c_void_p]
    lib.obs_sample_count.restype = c_ll
    lib.obs_sample_count.argtypes = [c_void_p]
    lib.obs_samples.argtypes = [c_void_p, ctypes.POINTER(c_double)]
    lib.obs_watched.restype = c_int
    lib.obs_watched.argtypes = [c_void_p, c_char_p]
    P = ctypes.POINTER
    lib.obs_drive.restype = c_int
    lib.obs_drive.argtypes = [c_void_p, c_char_p, c_ll, c_char_p, c_ll, c_char_p, c_ll, c_int,
                              c_char_p, c_ll, c_int, c_int, P(c_double), c_int, P(c_double),
                              c_int]
    lib.obs_req_size.restype = c_ll
    lib.obs_req_size.argtypes = [c_void_p]
    lib.obs_req_col.restype = P(c_double)
    lib.obs_req_col.argtypes = [c_void_p, c_int]
    lib.obs_req_ids.restype = P(ctypes.c_ulonglong)
    lib.obs_req_ids.argtypes = [c_void_p]
    lib.obs_req_has.restype = P(ctypes.c_ubyte)
    lib.obs_req_has.argtypes = [c_void_p]
    for name in ("obs_req_names", "obs_ctrl_names"):
        getattr(lib, name).restype = P(ctypes.c_char)
        getattr(lib, name).argtypes = [c_void_p, P(c_ll)]
    lib.obs_ended_size.restype = c_ll
    lib.obs_ended_size.argtypes = [c_void_p]
    lib.obs_ended.restype = P(ctypes.c_ulonglong)
    lib.obs_ended.argtypes = [c_void_p]
    lib.obs_drive_now.restype = c_int
    lib.obs_drive_now.argtypes = [c_void_p]
    lib.obs_req_encode.restype = P(ctypes.c_char)
    lib.obs_req_encode.argtypes = [c_void_p, ctypes.c_char_p, c_ll, ctypes.c_ulonglong, c_int,
                                   P(c_ll)]
    lib.obs_apply_answer.restype = c_int
    lib.obs_apply_answer.argtypes = [c_void_p, ctypes.c_char_p, c_ll, P(c_ll)]
    lib.obs_lost.restype = c_int
    lib.obs_lost.argtypes = [c_void_p]
    _LIB = lib
    return lib


class BadAnswer(ValueError):
    """The server's serialized answer cannot be read or does not fit the request."""


def _nul(names) -> tuple[bytes, int]:
    b = b"".join(n.encode() + b"\0" for n in names)
    return b, len(b)


class Observer:
    """One run's compiled loop (see ``observe.cpp``): measures, and drives after
    :meth:`drive`."""

    def __init__(self, *, record: bool, ring: bool, per_edge: bool, dt: float, observed_types,
                 edges, edge_start: dict[str, float], ring_length: float, constants: dict):
        self.lib = load()
        types, types_len = _nul(observed_types)
        edge_b, edge_len = _nul(edges)
        ring_names = list(edge_start)
        ring_b, ring_len = _nul(ring_names)
        offsets = (ctypes.c_double * max(1, len(ring_names)))(*[edge_start[e] for e in ring_names])
        c = constants
        self.ptr = self.lib.obs_new(int(record), int(ring), int(per_edge), dt, c["lookahead"],
                                    c["free_gap"], c["stop_below"], c["moving_above"],
                                    c["speed_tolerance"], c["logged_events"], types, types_len,
                                    edge_b, edge_len, ring_b, ring_len, offsets, ring_length)
        if not self.ptr:
            raise RuntimeError(self.lib.obs_error(None).decode(errors="replace"))

    def step(self) -> list[dict]:
        """Measures the step just simulated; returns its events (``{"collision": {…}}``,
        ``{"red_light": {…}}``, ``{"log": "…"}``), in the order they happened. A libsumo
        exception is raised as RuntimeError (the caller's guard makes it a SumoError)."""
        if self.lib.obs_step(self.ptr) != 0:
            raise RuntimeError(self.lib.obs_error(self.ptr).decode(errors="replace"))
        text = self.lib.obs_take_events(self.ptr)
        # (split at "\n" only: str.splitlines also splits at U+2028 and the like, which an id
        # may hold unescaped inside a JSON string)
        return [json.loads(line) for line in text.decode().split("\n") if line] if text else []

    def results(self) -> dict:
        return json.loads(self.lib.obs_results(self.ptr).decode())

    def samples(self):
        """The (t, x, v) samples: an (N, 3) numpy array where numpy is installed (the time-space
        diagram's matplotlib needs it anyway; a list of 2 million tuples cost 1.3 s more on a
        city), else a list of tuples."""
        n = self.lib.obs_sample_count(self.ptr)
        buf = (ctypes.c_double * (3 * n))()
        if n:
            self.lib.obs_samples(self.ptr, buf)
        try:
            import numpy as np
        except ImportError:
            it = iter(buf)
            return list(zip(it, it, it))
        return np.frombuffer(buf, dtype=np.float64).reshape(n, 3)

    # --- driving (a server commands the vehicles of the driven vTypes; sumo_rules._drive)

    # The request's columns in obs_req_col's order, by the names sumo_rules gives them.
    COLUMNS = ("v", "lv", "s", "ll", "allowed", "accel", "decel", "edecel", "mingap", "tau",
               "ldecel", "laccel", "stepping")

    def drive(self, *, driven, twins: dict, dawdling: dict, default_dawdles: bool,
              steppings: dict | None, ranges: dict | None, reach_m: float,
              no_leader_length: float, leader_length_as: float | None, command_tolerance: float,
              yield_tolerance: float, yield_hold: float, planning_margin: float,
              speed_mode: int) -> None:
        """From now on the vehicles of ``driven`` are driven (see ``Observer::step``)."""
        c_double = ctypes.c_double
        drv, drv_len = _nul(driven)
        tw, tw_len = _nul([x for kv in twins.items() for x in kv])
        dw, dw_len = _nul([x for t, d in dawdling.items() for x in (t, "1" if d else "0")])
        st, st_len = _nul([x for t, v in (steppings or {}).items() for x in (t, repr(float(v)))])
        dom = []
        bands = []
        if ranges is not None:
            for name in ("speed", "delta_v", "spacing"):
                dom.extend(ranges[name])
            bands = ranges.get("spacing_by_speed") or []
            for speed, (lo, hi, m) in bands:
                dom.extend((speed, lo, hi, m))
        dom_arr = (c_double * max(1, len(dom)))(*dom)
        params = (c_double * 7)(reach_m, no_leader_length,
                                math.nan if leader_length_as is None else leader_length_as,
                                command_tolerance, yield_tolerance, yield_hold, planning_margin)
        if self.lib.obs_drive(self.ptr, drv, drv_len, tw, tw_len, dw, dw_len, int(default_dawdles),
                              st, st_len, int(steppings is not None), int(ranges is not None),
                              dom_arr, len(bands), params, speed_mode) != 0:
            raise RuntimeError(self.lib.obs_error(self.ptr).decode(errors="replace"))

    def drive_now(self) -> bool:
        return bool(self.lib.obs_drive_now(self.ptr))

    def _names(self, fn) -> list[str]:
        n = ctypes.c_longlong()
        ptr = fn(self.ptr, ctypes.byref(n))
        if n.value == 0:
            return []
        return ctypes.string_at(ptr, n.value).decode().split("\0")[:-1]

    def request(self) -> tuple[list[str], list[int], dict, list[int]]:
        """This step's request as Python lists: (SUMO ids, proto ids, the columns by COLUMNS'
        names and ``has``, the ended proto ids) — what :meth:`encoded` serializes (the loop
        sends those bytes; the tests compare them with protobuf's)."""
        lib, p = self.lib, self.ptr
        n = lib.obs_req_size(p)
        cols = {name: lib.obs_req_col(p, k)[:n] if n else [] for k, name in enumerate(self.COLUMNS)}
        cols["has"] = [bool(x) for x in lib.obs_req_has(p)[:n]] if n else []
        ids = lib.obs_req_ids(p)[:n] if n else []
        m = lib.obs_ended_size(p)
        ended = lib.obs_ended(p)[:m] if m else []
        return self._names(lib.obs_req_names), ids, cols, ended

    def request_size(self) -> int:
        """How many vehicles this step's request holds."""
        return self.lib.obs_req_size(self.ptr)

    def request_names(self) -> list[str]:
        """The SUMO ids of this step's request, in its order."""
        return self._names(self.lib.obs_req_names)

    def encoded(self, stepping: bool):
        """``encode(session_id, step_index)`` for ``Session.step_encoded``: this step's request
        serialized as a ``StepRequest`` (``stepping``: with the sumo-idm model's
        ``idm_stepping_s``) — the same bytes protobuf writes for :meth:`request`'s columns."""
        def encode(session_id: str, step_index: int) -> bytes:
            sid = session_id.encode()
            n = ctypes.c_longlong()
            ptr = self.lib.obs_req_encode(self.ptr, sid, len(sid), step_index, int(stepping),
                                          ctypes.byref(n))
            return ctypes.string_at(ptr, n.value)
        return encode

    def apply_answer(self, answer: bytes) -> dict:
        """The server's answer (a ``StepResponse``'s bytes) read and applied; its counts
        (``step_index``, ``limited``, ``out_of_domain``, ``emergency_braking``,
        ``new_vehicles``, ``ended_freed``). :class:`BadAnswer` when it is malformed or does not
        fit the request (nothing applied)."""
        counts = (ctypes.c_longlong * 6)()
        rc = self.lib.obs_apply_answer(self.ptr, answer, len(answer), counts)
        if rc == -2:
            raise BadAnswer(self.lib.obs_error(self.ptr).decode(errors="replace"))
        if rc != 0:
            raise RuntimeError(self.lib.obs_error(self.ptr).decode(errors="replace"))
        return dict(zip(("step_index", "limited", "out_of_domain", "emergency_braking",
                         "new_vehicles", "ended_freed"), counts))

    def ctrl_names(self) -> list[str]:
        return self._names(self.lib.obs_ctrl_names)

    def lost(self) -> None:
        if self.lib.obs_lost(self.ptr) != 0:
            raise RuntimeError(self.lib.obs_error(self.ptr).decode(errors="replace"))

    def close(self) -> None:
        if self.ptr:
            self.lib.obs_free(self.ptr)
            self.ptr = None


if __name__ == "__main__":
    # ``python3 observe.py``: build into the cache and print the shared object's path (the SUMO
    # image does this at build time, with a compiler it removes after).
    print(build())
