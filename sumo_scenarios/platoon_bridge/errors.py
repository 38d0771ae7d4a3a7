"""Errors of the bridge, split by whether the simulation run can continue.

``can_continue`` is True only where SUMO's own model can take over the vehicles concerned
(``--on-server-loss sumo``); every other error ends the run. Each class has the process exit code
the command line uses.
"""

from __future__ import annotations

# Exit codes of ``python3 -m platoon_bridge``.
EXIT_OK = 0
EXIT_REGRESSION = 1
EXIT_USAGE = 2
EXIT_SERVER_UNREACHABLE = 3
EXIT_SERVER_LOST = 4
EXIT_SERVER_REFUSED = 5
EXIT_SUMO = 6
EXIT_DATA = 7


class BridgeError(Exception):
    """Base class. ``can_continue``: whether the run may go on without the server."""

    exit_code = 1
    can_continue = False


class UsageError(BridgeError):
    """Bad command-line arguments or configuration."""

    exit_code = EXIT_USAGE


class DataError(BridgeError):
    """Input data missing or malformed."""

    exit_code = EXIT_DATA


class ServerUnreachable(BridgeError):
    """No server answered at the start of a run (nothing was simulated)."""

    exit_code = EXIT_SERVER_UNREACHABLE

    def __init__(self, address: str, detail: str):
        super().__init__(f"no platoon server reachable at {address}: {detail} "
                         f"(start one with `platoon serve`, or pass --spawn-server)")
        self.address = address


class ServerLost(BridgeError):
    """The server stopped answering (or forgot the session) in the middle of a run.

    The model state of the vehicles concerned is gone, but SUMO can drive them on with its own
    car-following model, so the run *can* continue (``--on-server-loss sumo``)."""

    exit_code = EXIT_SERVER_LOST
    can_continue = True

    def __init__(self, step: int, vehicles: list[str], detail: str):
        shown = ", ".join(vehicles[:10]) + (f", … ({len(vehicles)} in all)" if len(vehicles) > 10 else "")
        super().__init__(f"lost the platoon server at step {step} ({detail}); "
                         f"vehicles concerned: {shown or 'none'}")
        self.step = step
        self.vehicles = list(vehicles)
        self.detail = detail


class ServerRefused(BridgeError):
    """The server refused a request (INVALID_ARGUMENT, FAILED_PRECONDITION, …): the bridge sent
    something wrong, or the model cannot serve this simulation (e.g. another dt). Retrying cannot
    help, so the run ends."""

    exit_code = EXIT_SERVER_REFUSED

    def __init__(self, what: str, code: str, detail: str, step: int | None = None,
                 vehicles: list[str] | None = None):
        at = f" at step {step}" if step is not None else ""
        super().__init__(f"the platoon server refused {what}{at}: {code}: {detail}")
        self.code = code
        self.detail = detail
        self.step = step
        self.vehicles = vehicles or []


class ServerAnswerInvalid(ServerRefused):
    """The server's answer to a Step cannot be read, or does not fit the request (another
    number of accelerations than vehicles, …): nothing of it was applied, and the run ends as
    for a refusal (a server of another protocol version or implementation)."""

    def __init__(self, step: int, vehicles: list[str], detail: str):
        BridgeError.__init__(self, f"the platoon server's answer to Step at step {step} is "
                                   f"unusable: {detail}")
        self.code = "INVALID_ANSWER"
        self.detail = detail
        self.step = step
        self.vehicles = list(vehicles)


class SumoError(BridgeError):
    """SUMO (libsumo or TraCI) reported an error or died."""

    exit_code = EXIT_SUMO

    def __init__(self, detail: str):
        super().__init__(f"SUMO error: {detail}")
