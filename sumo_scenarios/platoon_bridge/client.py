"""The gRPC client: one session per simulation, one batched columnar Step per simulation step."""

from __future__ import annotations

import time
from dataclasses import dataclass

import grpc

from . import stubs
from .errors import ServerLost, ServerRefused, ServerUnreachable

pb2, pb2_grpc = stubs.load()

# The Step method's full name (proto/platoon/v1/car_following.proto).
STEP_METHOD = "/platoon.v1.CarFollowing/Step"

# Status codes after which the server (or its state) is gone: SUMO may take over.
_LOST = {grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED,
         grpc.StatusCode.CANCELLED, grpc.StatusCode.UNKNOWN, grpc.StatusCode.INTERNAL}
# Status codes worth retrying with the same step index (the server answers a retry identically).
_RETRY = {grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.DEADLINE_EXCEEDED}


@dataclass
class StepResult:
    acceleration: list[float]
    limited: list[bool]
    new_vehicles: int
    ended_freed: int
    out_of_domain: int = 0
    emergency_braking: int = 0
    # Drop-in sessions: the model's share of each answer (1 = the model alone, 0 = the fallback).
    model_weight: list[float] | None = None


class IdMap:
    """SUMO string ids ↔ the proto's uint64 ids. An id gets a fresh number each time it (re)appears
    after having ended, so a vehicle that comes back (e.g. after a teleport) starts from zero
    state even if the server never saw its ``ended_ids``."""

    def __init__(self) -> None:
        self._next = 1
        self._num: dict[str, int] = {}

    def get(self, sumo_id: str) -> int:
        n = self._num.get(sumo_id)
        if n is None:
            n = self._next
            self._next += 1
            self._num[sumo_id] = n
        return n

    def end(self, sumo_id: str) -> int | None:
        return self._num.pop(sumo_id, None)

    def __contains__(self, sumo_id: str) -> bool:
        return sumo_id in self._num

    def known(self) -> list[str]:
        return list(self._num)


class Client:
    """A connection to ``platoon serve``.

    ``connect()`` waits (up to ``connect_timeout`` s) for the channel to be ready — gRPC's own
    readiness, no sleeping — and raises :class:`ServerUnreachable` otherwise."""

    def __init__(self, address: str, token: str | None = None, connect_timeout: float = 5.0,
                 call_timeout: float = 10.0):
        self.address = address
        self.token = token
        self.connect_timeout = connect_timeout
        self.call_timeout = call_timeout
        self.channel = None
        self.stub = None

    def _md(self):
        return (("authorization", f"Bearer {self.token}"),) if self.token else None

    def connect(self) -> "Client":
        self.channel = grpc.insecure_channel(self.address, options=[
            ("grpc.enable_retries", 0),
            ("grpc.max_receive_message_length", 64 << 20),
            ("grpc.max_send_message_length", 64 << 20),
        ])
        try:
            grpc.channel_ready_future(self.channel).result(timeout=self.connect_timeout)
        except grpc.FutureTimeoutError:
            self.channel.close()
            raise ServerUnreachable(self.address, f"not ready within {self.connect_timeout} s") from None
        self.stub = pb2_grpc.CarFollowingStub(self.channel)
        return self

    def close(self) -> None:
        if self.channel is not None:
            self.channel.close()
            self.channel = None

    def __enter__(self):
        return self.connect() if self.channel is None else self

    def __exit__(self, *exc):
        self.close()

    def get_model(self):
        try:
            return self.stub.GetModel(pb2.GetModelRequest(), timeout=self.call_timeout, metadata=self._md())
        except grpc.RpcError as e:
            if e.code() in _LOST:
                raise ServerUnreachable(self.address, f"GetModel: {e.code().name}: {e.details()}") from None
            raise ServerRefused("GetModel", e.code().name, e.details()) from None

    def open_session(self, dt: float, client_name: str = "platoon_bridge", safety: dict | None = None,
                     vehicle_idle_timeout_s: float = 0.0, session_idle_timeout_s: float = 0.0,
                     retries: int = 2, drop_in: bool = False,
                     simulator_keeps_safety: bool = False) -> "Session":
        """``drop_in``: the server's drop-in driving (domain blend, IDM fallback, the vehicle's
        limits, safe speed, action steps for any dt); off for replays, which must be the model
        alone. ``simulator_keeps_safety``: SUMO keeps the safe speed and every junction, signal
        and stop rule (the scenario loop, speed mode 27); the server keeps only what belongs to
        the model (domain, blend, fallback, the vehicle's accel, decel and allowed speed)."""
        req = pb2.OpenSessionRequest(dt_s=dt, client_name=client_name,
                                     vehicle_idle_timeout_s=vehicle_idle_timeout_s,
                                     session_idle_timeout_s=session_idle_timeout_s)
        if drop_in:
            req.drop_in.enabled = True
            req.drop_in.simulator_keeps_safety = simulator_keeps_safety
        if safety:
            req.safety.CopyFrom(pb2.SafetyLimits(**safety))
        try:
            resp = self.stub.OpenSession(req, timeout=self.call_timeout, metadata=self._md())
        except grpc.RpcError as e:
            if e.code() in _LOST:
                raise ServerUnreachable(self.address, f"OpenSession: {e.code().name}: {e.details()}") from None
            raise ServerRefused("OpenSession", e.code().name, e.details()) from None
        return Session(self, resp, dt, retries, safety)


class Session:
    """One simulation. ``step()`` sends every driven vehicle of one simulation step at once."""

    def __init__(self, client: Client, resp, dt: float, retries: int, safety: dict | None = None):
        self.client = client
        self.id = resp.session_id
        self.model = resp.model
        self.max_vehicles = resp.max_vehicles
        self.dt = dt
        self.retries = retries
        self.safety = dict(safety) if safety else None
        self.step_index = 0
        self.closed = False
        self.calls = 0
        self.call_s = 0.0
        self.limited = 0  # vehicle-steps whose acceleration the safety layer changed
        self.out_of_domain = 0  # drop-in: vehicle-steps outside the model's operating domain
        self.emergency_braking = 0  # drop-in: vehicle-steps braking beyond the vType's decel
        self.vehicle_steps = 0
        self._raw_step = None   # Step without (de)serializers, made on first use

    def step(self, ids: list[int], speed: list[float], leader_speed: list[float],
             spacing: list[float], leader_length: list[float] | None = None,
             has_leader: list[bool] | None = None, ended_ids: list[int] = (),
             names: list[str] | None = None, drop_in: dict | None = None) -> StepResult:
        """One batched request; ``names`` (the SUMO ids) only label errors; ``drop_in`` holds the
        drop-in columns by field name (``allowed_speed_mps``, ``decel_mps2``, …)."""
        req = pb2.StepRequest(session_id=self.id, step_index=self.step_index, vehicle_ids=ids,
                              speed_mps=speed, leader_speed_mps=leader_speed, spacing_m=spacing,
                              leader_length_m=leader_length or (), has_leader=has_leader or (),
                              ended_ids=ended_ids, **(drop_in or {}))
        resp = self._call(self.client.stub.Step, req,
                          lambda: names if names is not None else [str(i) for i in ids])
        self.counted(len(ids), sum(resp.limited), resp.out_of_domain, resp.emergency_braking)
        return StepResult(list(resp.acceleration_mps2), list(resp.limited), resp.new_vehicles,
                          resp.ended_freed, resp.out_of_domain, resp.emergency_braking,
                          list(resp.model_weight))

    def step_encoded(self, encode, names) -> bytes:
        """One request the caller serialized itself — ``encode(session_id, step_index)`` gives a
        ``StepRequest``'s bytes (the compiled loop's, see ``observe.cpp``) — and the answer as
        a ``StepResponse``'s bytes, which the caller reads and then counts (:meth:`counted`).
        ``names()`` lists the vehicles' SUMO ids, asked only for an error. Retries, errors and
        the step index as :meth:`step`."""
        if self._raw_step is None:
            # No serializers: gRPC sends and returns the bytes as they are.
            self._raw_step = self.client.channel.unary_unary(STEP_METHOD)
        return self._call(self._raw_step, encode(self.id, self.step_index), names)

    def counted(self, vehicles: int, limited: int, out_of_domain: int, emergency_braking: int):
        """One answer's counts, into the session's totals."""
        self.limited += limited
        self.out_of_domain += out_of_domain
        self.emergency_braking += emergency_braking
        self.vehicle_steps += vehicles

    def _call(self, method, req, names):
        """``method(req)`` with the retries of the same step index; the step index advances
        on success. ``names()``: the vehicles' SUMO ids for an error's message."""
        md = self.client._md()
        t0 = time.perf_counter()
        attempt = 0
        while True:
            try:
                resp = method(req, timeout=self.client.call_timeout, metadata=md)
                break
            except grpc.RpcError as e:
                code = e.code()
                if code in _RETRY and attempt < self.retries:
                    attempt += 1
                    time.sleep(0.05 * attempt)  # back-off between retries of the same step
                    continue
                who = names()
                if code in _LOST or code == grpc.StatusCode.NOT_FOUND:
                    raise ServerLost(self.step_index, who, f"{code.name}: {e.details()}") from None
                raise ServerRefused("Step", code.name, e.details(), self.step_index, who) from None
        self.call_s += time.perf_counter() - t0
        self.calls += 1
        self.step_index += 1
        return resp

    def close(self):
        """Closes the session; returns (steps, vehicles) or None if the server is gone."""
        if self.closed:
            return None
        self.closed = True
        try:
            r = self.client.stub.CloseSession(pb2.CloseSessionRequest(session_id=self.id),
                                              timeout=self.client.call_timeout,
                                              metadata=self.client._md())
            return r.steps, r.vehicles
        except grpc.RpcError:
            return None
