"""The plan-view figure: probability map, zone, window, landing cloud, release point, heading and wind.

Matplotlib's object API (``Figure`` with an Agg canvas), so no global backend is set.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from ..output.io import atomic_write_bytes


def _ring_line(ax, ring, **kw):
    r = np.vstack([ring, ring[:1]])
    return ax.plot(r[:, 1], r[:, 0], **kw)


def plan_figure(ctx, plan: dict, path: Path) -> Path:
    """Write plan.png (east right, north up, metres in the plan frame)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.5, 7.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    g = ctx.grid
    mesh = ax.pcolormesh(g["east_m"], g["north_m"], g["p"], cmap="Greens", vmin=0.0, vmax=1.0, shading="nearest",
                         alpha=0.55, rasterized=True)
    fig.colorbar(mesh, ax=ax, orientation="horizontal", fraction=0.04, pad=0.1,
                 label="P(landing in the zone) for a release at this point")
    r, t = ctx.release, ctx.target
    ln, le = r[0] + ctx.cloud.north_m, r[1] + ctx.cloud.east_m
    ax.scatter(le, ln, s=3, color="tab:blue", alpha=0.35, lw=0, label=f"landings ({ctx.cloud.n_ok})")
    for k, rings in enumerate(ctx.zone.rings()):
        for j, ring in enumerate(rings):
            _ring_line(ax, ring, color="tab:red", lw=1.6, label="drop zone" if k == j == 0 else None)
    c_off = np.array(ctx.cloud.centre(ctx.options.centre))
    for k, rings in enumerate(ctx.zone.translated(-c_off[0], -c_off[1]).rings()):  # the zone seen from the release
        for j, ring in enumerate(rings):
            _ring_line(ax, ring, color="tab:red", lw=0.8, ls=":", label="drop zone moved back by the drift" if k == j == 0 else None)
    for k, rings in enumerate(ctx.polygons):
        for j, ring in enumerate(rings):
            _ring_line(ax, ring, color="darkgreen", lw=2.0, ls="--",
                       label=f"release window P >= {ctx.options.p_min:g}" if k == j == 0 else None)
    cep = plan["dispersion"]["cep_m"]
    c = np.array([plan["landing_centre"]["north_m"], plan["landing_centre"]["east_m"]])
    if cep:
        a = np.linspace(0, 2 * math.pi, 129)
        ax.plot(c[1] + cep * np.sin(a), c[0] + cep * np.cos(a), color="tab:blue", lw=1.0, label=f"CEP {cep:.0f} m")
    ax.plot(t[1], t[0], marker="x", color="k", ms=10, mew=2, ls="none", label="target")
    ax.plot(r[1], r[0], marker="^", color="darkorange", ms=11, mec="k", ls="none", label="release point")
    span = max(np.ptp(g["north_m"]), np.ptp(g["east_m"]), np.ptp(ln), np.ptp(le), 1.0)
    h = math.radians(plan["release_point"]["heading_deg"])
    L = 0.15 * span
    ax.annotate("", xy=(r[1] + L * math.sin(h), r[0] + L * math.cos(h)), xytext=(r[1], r[0]),
                arrowprops={"arrowstyle": "-|>", "color": "darkorange", "lw": 2})
    ax.text(r[1] + L * math.sin(h) + 0.02 * span, r[0] + L * math.cos(h), "heading", color="darkorange", fontsize=8,
            va="center")
    for key, colour, yfrac in (("at_release", "tab:purple", 0.93), ("near_ground", "tab:gray", 0.83)):
        w = plan["wind"][key]
        if w["speed_mps"] > 0:
            u = (w["east_mps"] / w["speed_mps"], w["north_mps"] / w["speed_mps"])  # where the air moves to
            ax.annotate("", xy=(0.08 + 0.035 * u[0], yfrac + 0.035 * u[1]), xytext=(0.08 - 0.035 * u[0], yfrac - 0.035 * u[1]),
                        xycoords="axes fraction",
                        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 2})
            ax.text(0.14, yfrac, f"wind {w['speed_mps']:.1f} m/s at {w['altitude_m']:.0f} m", transform=ax.transAxes,
                    color=colour, fontsize=8, va="center")
    p = plan["probability"]
    ax.set_title(f"{plan['scenario']}: P(zone) = {100 * p['p']:.1f} % "
                 f"[{100 * p['ci95'][0]:.1f}, {100 * p['ci95'][1]:.1f}] ({plan['route']['name']} route)", fontsize=10)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, framealpha=0.85)
    ax.grid(True, lw=0.3, alpha=0.5)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    return atomic_write_bytes(path, buf.getvalue())
