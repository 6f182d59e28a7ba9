"""Paper-ready figures (each written as PDF and PNG)."""
from __future__ import annotations

from pathlib import Path

import functools

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

from ..core.io import atomic_path
from ..core.geometry import Circle
from ..core.scenario import Scenario
from .styles import method_style
from .tables import finite

__all__ = ["STYLE", "styled", "save_figure", "plot_map", "plot_route", "boxplots", "anytime_figure",
           "routes_figure", "two_panel_figure"]

#: rcParams applied inside every figure function (never at import time).
STYLE = {"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7,
         "xtick.labelsize": 8, "ytick.labelsize": 8, "savefig.bbox": "tight", "figure.dpi": 100}


def styled(fn):
    """Run a figure function under :data:`STYLE` (a ``matplotlib.rc_context``)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return fn(*args, **kwargs)
    return wrapper


def save_figure(fig, stem: str | Path) -> list[Path]:
    """Save ``fig`` as ``stem.pdf`` and ``stem.png`` (atomically) and close it."""
    stem = Path(stem)
    out = []
    for ext, kw in ((".pdf", {}), (".png", {"dpi": 200})):
        p = stem.with_suffix(ext)
        with atomic_path(p) as tmp:
            fig.savefig(tmp, format=ext[1:], **kw)
        out.append(p)
    plt.close(fig)
    return out


def plot_map(ax, scenario: Scenario, *, graph: bool = True, test_points: bool = True) -> None:
    """Draw domain, obstacles, (optionally) the graph and test points, start and goal."""
    d = scenario.domain
    ax.add_patch(plt.Rectangle((d.xmin, d.ymin), d.xmax - d.xmin, d.ymax - d.ymin,
                               fill=False, lw=0.8, color="black"))
    for ob in scenario.obstacles:
        if isinstance(ob, Circle):
            ax.add_patch(plt.Circle(ob.center, ob.radius, color="0.55", lw=0))
        else:
            ax.add_patch(plt.Polygon(ob.vertices, closed=True, color="0.55", lw=0))
    if graph and scenario.graph is not None:
        v, e = scenario.graph.vertices, scenario.graph.edges
        for i, j in e:
            ax.plot(*v[[i, j]].T, color="0.75", lw=0.6, ls="--", zorder=1)
        ax.plot(*v.T, "o", color="0.45", ms=3, zorder=2)
    if test_points:
        ax.plot(*scenario.test_points.T, "x", color="black", ms=4, mew=0.9, label="test points", zorder=4)
    ax.plot(*scenario.start, "^", color="black", ms=7, zorder=6, label="start")
    ax.plot(*scenario.goal, "*", color="black", ms=9, zorder=6, label="goal")
    ax.set_xlim(d.xmin, d.xmax)
    ax.set_ylim(d.ymin, d.ymax)
    ax.set_aspect("equal")


def plot_route(ax, route: dict, method: str | None = None, *, measurements: bool = True,
               label: str | None = None) -> None:
    """Draw a route's path and (optionally) its measurement points."""
    st = method_style(method or route["method"])
    path = np.asarray(route["path"])
    lab = label or f"{st.label}: J={route['objective']:.2f}" + ("" if route["feasible"] else " (infeasible)")
    ax.plot(*path.T, color=st.color, lw=1.6, label=lab, zorder=5,
            ls=st.linestyle if route["feasible"] else ":")
    if measurements:
        m = np.asarray(route["measurements"])
        ax.plot(*m.T, ".", color=st.color, ms=3, zorder=5)


@styled
def boxplots(rows: list[dict], methods: list[str], stem: str | Path) -> list[Path]:
    """Box plots of objective (feasible routes) and runtime (log axis) per method."""
    fig, axes = plt.subplots(1, 2, figsize=(7.0, 2.8))
    labels = [method_style(m).label for m in methods]
    obj = [[r["objective"] for r in rows if r["method"] == m and r["feasible"]] for m in methods]
    rt = [[r["runtime_s"] for r in rows if r["method"] == m and finite(r["runtime_s"])] for m in methods]
    for ax, data, title in ((axes[0], obj, "Objective Tr(posterior cov.)"), (axes[1], rt, "Runtime (s)")):
        bp = ax.boxplot([d if d else [np.nan] for d in data], patch_artist=True, widths=0.6)
        for patch, m in zip(bp["boxes"], methods):
            patch.set_facecolor(method_style(m).color)
            patch.set_alpha(0.55)
        ax.set_xticks(range(1, len(methods) + 1), labels, rotation=20, ha="right")
        ax.set_title(title, pad=12)
        ax.grid(axis="y", alpha=0.3)
    axes[1].set_yscale("log")
    for i, (m, d) in enumerate(zip(methods, obj)):
        n_all = sum(r["method"] == m for r in rows)
        axes[0].annotate(f"{len(d)}/{n_all} feas.", (i + 1, 1.0), xycoords=("data", "axes fraction"),
                         ha="center", va="bottom", fontsize=6)
    fig.tight_layout()
    return save_figure(fig, stem)


@styled
def anytime_figure(curves: dict, stem: str | Path) -> list[Path]:
    """Median anytime profiles, one panel per layout kind: J of the best verified route held
    against wall time (log axis). ``curves`` as from
    :func:`pipeline.experiments.comparisons.median_profiles`; a curve is drawn where it is
    finite (at least half of the kind's instances hold a verified route)."""
    grid, kinds = np.asarray(curves["grid"]), curves["kinds"]
    fig, axes = plt.subplots(1, len(kinds), figsize=(2.6 * len(kinds) + 1.0, 2.6), squeeze=False)
    handles: dict = {}
    for ax, (kind, c) in zip(axes[0], kinds.items()):
        for m, med in c["median"].items():
            med = np.asarray(med, float)
            ok = np.isfinite(med)
            if ok.any():
                st = method_style(m)
                (h,) = ax.step(grid[ok], med[ok], where="post", color=st.color, label=st.label, lw=1.2,
                               ls=st.linestyle)
                handles.setdefault(st.label, h)
        ax.set_xscale("log")
        ax.set_title(f"{kind} ({c['n']} instances)")
        ax.set_xlabel("wall time (s)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("median J of best verified route")
    fig.legend(list(handles.values()), list(handles), loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    fig.tight_layout()
    return save_figure(fig, stem)


@styled
def routes_figure(scenario: Scenario, routes: dict[str, dict], stem: str | Path) -> list[Path]:
    """One instance's routes of all methods on the map."""
    fig, ax = plt.subplots(figsize=(4.6, 4.6))
    plot_map(ax, scenario)
    for m, r in routes.items():
        plot_route(ax, r, m)
    ax.set_title(f"{scenario.name}: budget {scenario.budget:g}, {scenario.n_measurements} measurements")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, frameon=False)
    return save_figure(fig, stem)


@styled
def two_panel_figure(scenario: Scenario, panels: list[tuple[dict, np.ndarray, str]],
                     stem: str | Path) -> list[Path]:
    """Side-by-side panels, each ``(route, initial_guess_polyline, title)``."""
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.8))
    for ax, (route, init, title) in zip(np.atleast_1d(axes), panels):
        plot_map(ax, scenario, graph=False)
        ax.plot(*np.asarray(init).T, color="0.3", lw=1.0, ls="--", label="initial guess")
        plot_route(ax, route)
        ax.set_title(title)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.04), ncol=1, frameon=False)
    fig.tight_layout()
    return save_figure(fig, stem)


def _cartopy_projection(crs: str):
    """A cartopy projection for a proj string; north polar stereographic handled exactly."""
    import cartopy.crs as ccrs
    import pyproj

    import warnings

    c = pyproj.CRS.from_user_input(crs)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)   # proj-string round trip is exact here
        p = c.to_dict()
    if p.get("proj") == "stere" and float(p.get("lat_0", 0)) == 90:
        return ccrs.NorthPolarStereo(central_longitude=float(p.get("lon_0", 0)),
                                     true_scale_latitude=float(p.get("lat_ts", 90)))
    return ccrs.Projection(c)
