"""The paper's metrics on positions, as ``crates/core/src/metrics.rs`` defines them.

For window n, follower i in 2..I and step t in 2..T (the leader and the shared initial state are
excluded): AE = |x - x_hat|; window MAE = mean over the (I-1)(T-1) terms; PMaAE = max;
MAE = mean over windows of the window MAE; MMaAE = mean over windows of PMaAE.
"""

from __future__ import annotations


def window_errors(recorded: list[list[float]], generated: list[list[float]]) -> list[list[float]]:
    return [[abs(recorded[i][t] - generated[i][t]) for t in range(1, len(recorded[i]))]
            for i in range(1, len(recorded))]


def window_mae(ae: list[list[float]]) -> float:
    n = sum(len(r) for r in ae)
    return sum(sum(r) for r in ae) / n


def pmaae(ae: list[list[float]]) -> float:
    return max(max(r) for r in ae)


def aggregate(errors: list[list[list[float]]]) -> dict:
    n = len(errors)
    if n == 0:
        return {"windows": 0, "mae_m": 0.0, "mmaae_m": 0.0}
    wm = [window_mae(e) for e in errors]
    wp = [pmaae(e) for e in errors]
    fol = len(errors[0])
    follower = [sum(sum(e[i]) / len(e[i]) for e in errors) / n for i in range(fol)]
    return {"windows": n, "mae_m": sum(wm) / n, "mmaae_m": sum(wp) / n,
            "follower_mae_m": follower, "window_mae_m": wm, "pmaae_m": wp}
