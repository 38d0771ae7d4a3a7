#!/usr/bin/python3
"""A complete, plain-Python client of `platoon serve` (docs/grpc.md).

Opens a session, drives a platoon of 3 vehicles for a few steps with the server's accelerations
(Euler kinematics, as SUMO does), shows a retry and a refused request, ends one vehicle, closes.

Needs only Debian packages: python3-grpcio python3-protobuf protobuf-compiler
protobuf-compiler-grpc. The stubs are generated at start-up with Debian's protoc (the same
command as in docs/grpc.md) into a temporary folder; nothing from this repository is imported.

    platoon serve --model idm            # in another terminal (loopback, port 50051)
    /usr/bin/python3 docs/examples/python_client.py --server 127.0.0.1:50051

Exit status: 0 done, 1 the server refused a request unexpectedly, 3 server unreachable.
"""

from __future__ import annotations

import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import grpc

DEFAULT_PROTO_DIR = Path(__file__).resolve().parents[2] / "proto"


def load_stubs(proto_dir: Path):
    """Runs Debian's protoc + grpc_python_plugin on the contract; returns (pb2, pb2_grpc)."""
    protoc, plugin = shutil.which("protoc"), shutil.which("grpc_python_plugin")
    if not protoc or not plugin:
        sys.exit("need protoc and grpc_python_plugin: "
                 "apt-get install protobuf-compiler protobuf-compiler-grpc")
    out = tempfile.mkdtemp(prefix="platoon-stubs.")
    atexit.register(shutil.rmtree, out, ignore_errors=True)
    subprocess.run([protoc, f"-I{proto_dir}", f"--python_out={out}", f"--grpc_python_out={out}",
                    f"--plugin=protoc-gen-grpc_python={plugin}",
                    "platoon/v1/car_following.proto"], check=True)
    sys.path.insert(0, out)  # platoon/v1/ becomes an importable (namespace) package
    from platoon.v1 import car_following_pb2, car_following_pb2_grpc
    return car_following_pb2, car_following_pb2_grpc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--server", default="127.0.0.1:50051", metavar="HOST:PORT")
    ap.add_argument("--token", default=os.environ.get("PLATOON_TOKEN"),
                    help="bearer token if the server requires one (default $PLATOON_TOKEN)")
    ap.add_argument("--proto-dir", type=Path, default=DEFAULT_PROTO_DIR,
                    help="folder holding platoon/v1/car_following.proto (default %(default)s)")
    ap.add_argument("--steps", type=int, default=10)
    a = ap.parse_args()

    pb2, pb2_grpc = load_stubs(a.proto_dir)
    # Every call carries the token (if any) as `authorization: Bearer TOKEN`.
    md = (("authorization", f"Bearer {a.token}"),) if a.token else None
    channel = grpc.insecure_channel(a.server)
    try:
        grpc.channel_ready_future(channel).result(timeout=5)
    except grpc.FutureTimeoutError:
        print(f"server {a.server} unreachable", file=sys.stderr)
        return 3
    stub = pb2_grpc.CarFollowingStub(channel)

    try:
        model = stub.GetModel(pb2.GetModelRequest(), metadata=md, timeout=5)
        print(f"model {model.name} ({model.kind}, {model.content_hash}), dt = {model.dt_s} s")
        for inp in model.inputs:
            print(f"  input {inp.name} [{inp.unit}]: {inp.definition}")
        # dt must equal the model's dt; 0 means any dt is accepted (IDM).
        dt = model.dt_s or 0.5
        opened = stub.OpenSession(pb2.OpenSessionRequest(dt_s=dt, client_name="python_client.py"),
                                  metadata=md, timeout=5)
    except grpc.RpcError as e:
        print(f"refused: {e.code().name}: {e.details()}", file=sys.stderr)
        return 1
    sid = opened.session_id
    print(f"session {sid[:8]}…: vehicle idle timeout {opened.vehicle_idle_timeout_s} s, "
          f"session idle timeout {opened.session_idle_timeout_s} s, "
          f"max {opened.max_vehicles} vehicles")

    # A platoon on one lane: vehicle 1 leads (free road), 2 follows 1, 3 follows 2.
    ids = [1, 2, 3]
    x = [60.0, 35.0, 10.0]        # front bumper positions (m)
    v = [12.0, 12.0, 12.0]        # speeds (m/s)
    length = [4.5, 4.5, 4.5]      # vehicle lengths (m)
    rc = 0
    try:
        step = 0
        while step < a.steps:
            last = step == a.steps - 1
            active = [i for i in range(len(ids)) if not (last and ids[i] == 3)]
            req = pb2.StepRequest(
                session_id=sid, step_index=step,
                vehicle_ids=[ids[i] for i in active],
                speed_mps=[v[i] for i in active],
                # the vehicle ahead: index i-1; the leader has none (values are ignored there)
                leader_speed_mps=[v[i - 1] if i else 0.0 for i in active],
                spacing_m=[x[i - 1] - x[i] if i else 0.0 for i in active],
                leader_length_m=[length[i - 1] if i else length[i] for i in active],
                has_leader=[i > 0 for i in active],
                # on the last step vehicle 3 has left the simulation: free its state
                ended_ids=[3] if last else [])

            if step == 3:
                # A request the server refuses (negative speed) changes no state: the same
                # step_index is then sent again with valid values.
                bad = pb2.StepRequest()
                bad.CopyFrom(req)
                bad.speed_mps[0] = -1.0
                try:
                    stub.Step(bad, metadata=md, timeout=5)
                    print("expected INVALID_ARGUMENT", file=sys.stderr)
                    rc = 1
                except grpc.RpcError as e:
                    print(f"  step {step}: refused as expected: {e.code().name}: {e.details()}")

            resp = stub.Step(req, metadata=md, timeout=5)

            if step == 5:
                # A retry (e.g. after a timeout) with the same step_index and the same inputs
                # gets the same answer and advances nothing.
                again = stub.Step(req, metadata=md, timeout=5)
                same = list(again.acceleration_mps2) == list(resp.acceleration_mps2)
                print(f"  step {step}: retried, same answer: {same}")
                rc = rc or (0 if same else 1)

            acc = dict(zip(req.vehicle_ids, resp.acceleration_mps2))
            # Euler update with a(t) over dt (the project's and SUMO's kinematics).
            for i in active:
                v[i] = max(0.0, v[i] + acc[ids[i]] * dt)
                x[i] += v[i] * dt
            print(f"  step {resp.step_index}: new {resp.new_vehicles} ended {resp.ended_freed}  "
                  + "  ".join(f"veh {k}: a={a_:+.3f} m/s² v={v[ids.index(k)]:.2f} m/s"
                              for k, a_ in acc.items()))
            step += 1

        # Out of order (skipping a step index) is FAILED_PRECONDITION.
        try:
            stub.Step(pb2.StepRequest(session_id=sid, step_index=step + 5), metadata=md, timeout=5)
            rc = 1
        except grpc.RpcError as e:
            print(f"  out of order: {e.code().name}: {e.details()}")
            rc = rc or (0 if e.code() == grpc.StatusCode.FAILED_PRECONDITION else 1)
    except grpc.RpcError as e:
        # UNAVAILABLE / DEADLINE_EXCEEDED: retry the same step_index; anything else is a bug
        # in the request (the message names the field and index) or a lost session (NOT_FOUND).
        print(f"refused: {e.code().name}: {e.details()}", file=sys.stderr)
        rc = 1
    finally:
        try:
            closed = stub.CloseSession(pb2.CloseSessionRequest(session_id=sid), metadata=md,
                                       timeout=5)
            print(f"closed: {closed.steps} steps, {closed.vehicles} vehicles held")
        except grpc.RpcError as e:
            print(f"close: {e.code().name}: {e.details()}", file=sys.stderr)
            rc = 1
        channel.close()
    return rc


if __name__ == "__main__":
    sys.exit(main())
