"""Plots: SVG line charts written by hand (no plotting library) and the time-space diagram as
PNG (matplotlib, optional: ``platoon-bridge[plots]`` or Debian's python3-matplotlib)."""

from __future__ import annotations

from html import escape

COLOURS = ["#000000", "#1f77b4", "#d62728", "#2ca02c", "#9467bd"]


def line_svg(title: str, xlabel: str, ylabel: str, series: list[tuple[str, str, str, list, list]],
             width: int = 760, height: int = 460) -> str:
    """``series``: (label, colour, dash, xs, ys)."""
    xs_all = [x for s in series for x in s[3]]
    ys_all = [y for s in series for y in s[4]]
    x0, x1 = min(xs_all), max(xs_all)
    y0, y1 = min(ys_all), max(ys_all)
    if x1 == x0:
        x1 = x0 + 1
    if y1 == y0:
        y1 = y0 + 1
    L, R, T, B = 70, 170, 40, 50
    pw, ph = width - L - R, height - T - B

    def px(x):
        return L + (x - x0) / (x1 - x0) * pw

    def py(y):
        return T + ph - (y - y0) / (y1 - y0) * ph

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="{L}" y="20" font-size="14">{escape(title)}</text>',
           f'<rect x="{L}" y="{T}" width="{pw}" height="{ph}" fill="none" stroke="#888"/>']
    for k in range(6):
        xv = x0 + (x1 - x0) * k / 5
        yv = y0 + (y1 - y0) * k / 5
        out.append(f'<text x="{px(xv):.1f}" y="{T + ph + 16}" text-anchor="middle">{xv:.0f}</text>')
        out.append(f'<text x="{L - 6}" y="{py(yv) + 4:.1f}" text-anchor="end">{yv:.0f}</text>')
    out.append(f'<text x="{L + pw / 2}" y="{height - 12}" text-anchor="middle">{escape(xlabel)}</text>')
    out.append(f'<text x="16" y="{T + ph / 2}" transform="rotate(-90 16 {T + ph / 2})" '
               f'text-anchor="middle">{escape(ylabel)}</text>')
    seen = []
    for label, colour, dash, xs, ys in series:
        pts = " ".join(f"{px(x):.1f},{py(y):.1f}" for x, y in zip(xs, ys))
        d = f' stroke-dasharray="{dash}"' if dash else ""
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="1.4"{d}/>')
        if label and label not in seen:
            seen.append(label)
            yy = T + 14 * len(seen)
            out.append(f'<line x1="{L + pw + 10}" y1="{yy}" x2="{L + pw + 34}" y2="{yy}" '
                       f'stroke="{colour}" stroke-width="1.4"{d}/>')
            out.append(f'<text x="{L + pw + 38}" y="{yy + 4}">{escape(label)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def window_svg(run) -> str:
    """Positions over time of one replayed window: record (solid), server model (dashed),
    SUMO IDM (dotted)."""
    w = run.window
    t = [w.t0 + w.dt * k for k in range(w.samples)]
    series = []
    for i in range(w.vehicles):
        c = COLOURS[i % len(COLOURS)]
        series.append(("recorded" if i == 0 else "", c, "", t, w.x[i]))
        if i > 0:
            series.append(("model via SUMO" if i == 1 else "", c, "6 3", t, run.x[i]))
            if run.x_idm:
                series.append(("SUMO IDM" if i == 1 else "", c, "2 2", t, run.x_idm[i]))
    return line_svg(f"replay of {w.id}", "t (s)", "x (m)", series)


def speed_colour(v: float, vmax: float) -> tuple[int, int, int]:
    """Red (stopped) → yellow → green (fast)."""
    f = max(0.0, min(1.0, v / vmax if vmax > 0 else 0.0))
    if f < 0.5:
        return 220, int(40 + 400 * f), 40
    return int(220 - 380 * (f - 0.5)), 220, 40


def have_matplotlib() -> bool:
    """Whether the time-space diagram can be drawn (matplotlib is optional)."""
    import importlib.util
    return importlib.util.find_spec("matplotlib") is not None


# Up to this many samples the diagram draws each as a dot; beyond, a grid of mean speeds.
DOTS_UP_TO = 200_000
GRID_CELLS = (500, 250)   # time × position cells of that grid


def time_space_png(samples, t_end: float, x_len: float,
                   vmax: float, title: str = "", ylabel: str = "position (m)") -> bytes:
    """A time-space diagram as PNG (Debian's matplotlib): time to the right, position upwards,
    each (t, x, v) sample (a list of tuples or an (N, 3) array) a dot coloured by speed (above
    DOTS_UP_TO samples, each cell of a GRID_CELLS grid coloured by its mean speed), with axes,
    units and a speed colour bar."""
    import io

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5.5), dpi=100)
    if len(samples):
        # One float array, not three tuples: matplotlib converts a tuple of Python floats
        # element by element through numpy's masked arrays (10 s for 600,000 samples, measured).
        import numpy as np
        tx = np.asarray(samples, dtype=float)
        t, x, v = tx[:, 0], tx[:, 1], tx[:, 2]
        norm = dict(cmap="RdYlGn", vmin=0.0, vmax=max(vmax, 1e-6))
        if len(tx) <= DOTS_UP_TO:
            sc = ax.scatter(t, x, c=v, s=1.2, linewidths=0, rasterized=True, **norm)
        else:
            # Too many dots to tell apart (a city): each cell of a time × position grid coloured
            # by the mean speed of the samples in it, empty cells left white.
            ext = [[0, t_end if t_end > 0 else 1], [0, x_len if x_len > 0 else 1]]
            n, te, xe = np.histogram2d(t, x, bins=GRID_CELLS, range=ext)
            vs, _, _ = np.histogram2d(t, x, bins=GRID_CELLS, range=ext, weights=v)
            mean = np.ma.masked_where(n == 0, vs / np.maximum(n, 1))
            sc = ax.pcolormesh(te, xe, mean.T, shading="flat", rasterized=True, **norm)
        fig.colorbar(sc, ax=ax, label="speed (m/s)", pad=0.015)
    ax.set_xlim(0, t_end if t_end > 0 else 1)
    ax.set_ylim(0, x_len if x_len > 0 else 1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
