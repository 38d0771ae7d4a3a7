"""The part of a co-simulation step that every driver shares (replay and scenario).

After SUMO's step and after the driver has read SUMO and built the request,
:meth:`ServerDriver.drive` sends one batched ``Step`` for the driven vehicles, applies each answer
as the vehicle's next speed by the project's kinematics (Euler: ``v + a·dt``, floored at 0, which is
SUMO's own update, so a replay equals offline generation), and, when the server is lost and the
run was asked to go on (``on_server_loss="sumo"``), hands the vehicles back to SUMO (speed -1,
speed mode 31: SUMO's own model and checks) once, records why, and drives nothing more.
"""

from __future__ import annotations

import time

from .client import Session
from .errors import ServerLost
from .sim import Sumo


class ServerDriver:
    """``drive(...)`` once per simulation step; ``lost`` is ``None`` until the server is lost."""

    def __init__(self, sumo: Sumo, session: Session | None, dt: float, on_server_loss: str,
                 log, what_drives_then: str):
        self.sumo = sumo
        self.session = session
        self.dt = dt
        self.on_server_loss = on_server_loss
        self.log = log
        self.what_drives_then = what_drives_then
        self.lost: dict | None = None
        # Wall time of the last call's gRPC part and its applying part (bench's breakdown).
        self.call_s = 0.0
        self.apply_s = 0.0
        # Vehicles whose speed a caller of :meth:`step` now commands (handed back on loss).
        self.commanding: set[str] = set()

    @property
    def driving(self) -> bool:
        """Whether the server drives (there is a session and it was not lost)."""
        return self.session is not None and self.lost is None

    def step(self, names: list[str], ids: list[int], speed: list[float],
             leader_speed: list[float], spacing: list[float], leader_length: list[float],
             has_leader: list[bool] | None = None, ended: list[int] = (),
             drop_in: dict | None = None, hand_back=None):
        """One ``Step``; the answer (a :class:`StepResult`) for the caller to apply, or ``None``
        when the server was lost and the run goes on with SUMO (``on_server_loss="sumo"``: the
        vehicles of ``hand_back`` go back to SUMO — a list, or a function that lists them, asked
        only then)."""
        return self._call(lambda: self.session.step(ids, speed, leader_speed, spacing,
                                                    leader_length, has_leader, ended,
                                                    names=names, drop_in=drop_in),
                          names if hand_back is None else hand_back)

    def step_encoded(self, encode, names, hand_back):
        """:meth:`step` for a request the caller serialized (``Session.step_encoded``): the
        answer's bytes, or ``None`` when the server was lost and the run goes on with SUMO.
        ``names()`` labels errors; ``hand_back``: a list, or a function listing them."""
        return self._call(lambda: self.session.step_encoded(encode, names), hand_back)

    def _call(self, call, hand_back):
        t0 = time.perf_counter()
        try:
            r = call()
        except ServerLost as e:
            if self.on_server_loss != "sumo":
                raise
            self._lost(e, hand_back() if callable(hand_back) else hand_back)
            self.call_s = time.perf_counter() - t0
            return None
        self.call_s = time.perf_counter() - t0
        return r

    def _lost(self, e: ServerLost, names: list[str]) -> None:
        self.lost = {"step": e.step, "sim_time_s": self.sumo.t.simulation.getTime(),
                     "vehicles": e.vehicles, "detail": e.detail}
        self.log(f"warning: {e}; {self.what_drives_then}")
        V = self.sumo.t.vehicle
        with self.sumo.guard("handing vehicles back to SUMO"):
            for name in names:
                V.setSpeed(name, -1)
                V.setSpeedMode(name, 31)
        self.commanding.clear()

    def drive(self, names: list[str], ids: list[int], speed: list[float],
              leader_speed: list[float], spacing: list[float], leader_length: list[float],
              has_leader: list[bool] | None = None, ended: list[int] = (),
              drop_in: dict | None = None, hand_back: list[str] | None = None):
        """One ``Step`` for the vehicles ``names`` (parallel to the other lists), their next
        speeds set from the answer, which is returned (a :class:`StepResult`). On server loss
        with ``on_server_loss="sumo"``: the vehicles of ``hand_back`` (default ``names``) go back
        to SUMO and ``None`` is returned; with ``"fail"`` the :class:`ServerLost` propagates."""
        r = self.step(names, ids, speed, leader_speed, spacing, leader_length, has_leader,
                      ended, drop_in, hand_back)
        if r is None:
            self.apply_s = 0.0
            return None
        t1 = time.perf_counter()
        V, dt = self.sumo.t.vehicle, self.dt
        with self.sumo.guard("applying accelerations"):
            for name, v, a in zip(names, speed, r.acceleration):
                V.setSpeed(name, max(0.0, v + a * dt))
        self.apply_s = time.perf_counter() - t1   # (step() measured call_s)
        return r
