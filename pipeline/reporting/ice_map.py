"""Maps of no-go ice: the concentration raster, the no-go cells, land and ice pieces, routes.

:func:`draw_nogo_ice` draws onto any matplotlib axes in planning units (the report
author can call it on the Arctic map); :func:`ice_map_figure` writes a
stand-alone map (PDF + PNG).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import plt, save_figure

__all__ = ["draw_nogo_ice", "ice_map_figure"]


def draw_nogo_ice(ax, xs: np.ndarray, ys: np.ndarray, nogo: np.ndarray, ice_pieces=(), *,
                  sic: np.ndarray | None = None, label: str = "no-go ice") -> None:
    """Draw the concentration (optional, greyscale-blue), the no-go cells (red) and the
    buffered convex ice pieces (outlined) on ``ax`` (planning units)."""
    h = float(xs[1] - xs[0]) if len(xs) > 1 else 1.0
    ext = (xs[0] - h / 2, xs[-1] + h / 2, ys[0] - h / 2, ys[-1] + h / 2)
    if sic is not None:
        ax.imshow(np.ma.masked_invalid(sic), origin="lower", extent=ext, cmap="Blues", vmin=0, vmax=1,
                  alpha=0.6, zorder=0, interpolation="nearest")
    cells = np.ma.masked_where(~np.asarray(nogo, bool), np.ones_like(nogo, float))
    ax.imshow(cells, origin="lower", extent=ext, cmap="Reds", vmin=0, vmax=1.5, alpha=0.8, zorder=1,
              interpolation="nearest")
    for k, v in enumerate(ice_pieces):
        ax.add_patch(plt.Polygon(np.asarray(v), closed=True, fill=False, ec="#b2182b", lw=0.4, zorder=2,
                                 label=label if k == 0 else None))


def ice_map_figure(scenario, land_pieces, ice_pieces, raster, stem: str | Path, routes: dict | None = None,
                   title: str = "") -> list[Path]:
    """Land (grey), no-go cells and ice pieces, start/goal and ``routes`` {label: route}
    (labels containing "land only" are dashed; one colour per label without it)."""
    xs, ys, sic, nogo = raster
    fig, ax = plt.subplots(figsize=(6.5, 6.0))
    draw_nogo_ice(ax, xs, ys, nogo, ice_pieces, sic=sic)
    for v in land_pieces:
        ax.add_patch(plt.Polygon(np.asarray(v), closed=True, color="0.55", lw=0, zorder=3))
    colours = {}
    for name, r in (routes or {}).items():
        p = np.asarray(r["path"])
        key = name.replace(" land only", "").replace(" ice", "")      # same colour per budget/method
        c = colours.setdefault(key, plt.get_cmap("tab10")(len(colours) % 10))
        ax.plot(p[:, 0], p[:, 1], lw=1.2, color=c, ls="--" if "land only" in name else "-", label=name, zorder=4)
    ax.plot(*scenario.start, "g^", ms=6, zorder=5, label="start")
    ax.plot(*scenario.goal, "ks", ms=5, zorder=5, label="goal")
    t = np.asarray(scenario.test_points)
    ax.plot(t[:, 0], t[:, 1], "x", color="orange", ms=3, zorder=5, label="test points")
    d = scenario.domain
    ax.set_xlim(d.xmin, d.xmax)
    ax.set_ylim(d.ymin, d.ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (100 km)")
    ax.set_ylabel("y (100 km)")
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=6)
    return save_figure(fig, stem)
