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

__all__ = ["METHOD_STYLE", "STYLE", "styled", "save_figure", "plot_map", "plot_route", "boxplots", "anytime_figure",
           "routes_figure", "two_panel_figure", "arctic_figure"]

#: Okabe-Ito colours (colour-blind safe), one per method.
METHOD_STYLE = {
    "hierarchical": {"color": "#D55E00", "label": "Hierarchical (ours)"},
    "graph": {"color": "#0072B2", "label": "Graph only"},
    "direct_ipopt": {"color": "#009E73", "label": "CasADi-IPOPT (direct)"},
    "cmaes": {"color": "#CC79A7", "label": "CMA-ES"},
    "hierarchical_coupled": {"color": "#E69F00", "label": "Hierarchical, coupled segments (ours)"},
    "hierarchical_polish": {"color": "#56B4E9", "label": "Hierarchical + joint polish (ours)"},
    "direct_ipopt_warm": {"color": "#009E73", "label": "CasADi-IPOPT, warm start", "linestyle": "--"},
    "cmaes_warm": {"color": "#CC79A7", "label": "CMA-ES, warm start", "linestyle": "--"},
    "hierarchical_no_allocation": {"color": "#D55E00", "label": "Ablation: no allocation", "linestyle": ":"},
    "hierarchical_no_pruning": {"color": "#D55E00", "label": "Ablation: no pruning", "linestyle": "-."},
    "hierarchical_no_graph": {"color": "#000000", "label": "Ablation: no graph stage", "linestyle": ":"},
}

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


def _style(method: str) -> dict:
    return METHOD_STYLE.get(method, {"color": "black", "label": method})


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
    st = _style(method or route["method"])
    path = np.asarray(route["path"])
    lab = label or f"{st['label']}: J={route['objective']:.2f}" + ("" if route["feasible"] else " (infeasible)")
    ax.plot(*path.T, color=st["color"], lw=1.6, label=lab, zorder=5,
            ls="-" if route["feasible"] else ":")
    if measurements:
        m = np.asarray(route["measurements"])
        ax.plot(*m.T, ".", color=st["color"], ms=3, zorder=5)


@styled
def boxplots(rows: list[dict], methods: list[str], stem: str | Path) -> list[Path]:
    """Box plots of objective (feasible routes) and runtime (log axis) per method."""
    fig, axes = plt.subplots(1, 2, figsize=(7.0, 2.8))
    labels = [_style(m)["label"] for m in methods]
    obj = [[r["objective"] for r in rows if r["method"] == m and r["feasible"]] for m in methods]
    rt = [[r["runtime_s"] for r in rows if r["method"] == m and np.isfinite(r["runtime_s"])] for m in methods]
    for ax, data, title in ((axes[0], obj, "Objective Tr(posterior cov.)"), (axes[1], rt, "Runtime (s)")):
        bp = ax.boxplot([d if d else [np.nan] for d in data], patch_artist=True, widths=0.6)
        for patch, m in zip(bp["boxes"], methods):
            patch.set_facecolor(_style(m)["color"])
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
                st = _style(m)
                (h,) = ax.step(grid[ok], med[ok], where="post", color=st["color"], label=st["label"], lw=1.2,
                               ls=st.get("linestyle", "-"))
                handles.setdefault(st["label"], h)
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


@styled
def arctic_figure(scenario: Scenario, routes: dict[str, dict], field, stem: str | Path,
                  *, cartopy_dir: str | Path | None = None, title: str = "") -> list[Path]:
    """Routes on the sea-ice field in the planning projection, with coastlines and graticule.

    ``field`` is an xarray DataArray on planning-grid coordinates ``x``, ``y``
    (planning units); coastlines come from Natural Earth through cartopy's
    offline ``pre_existing_data_dir`` when ``cartopy_dir`` is given.
    """
    import cartopy
    import cartopy.crs as ccrs
    import cartopy.feature as cfeature

    if cartopy_dir is not None:
        cartopy.config["pre_existing_data_dir"] = str(cartopy_dir)
    proj = _cartopy_projection(scenario.crs)
    s = scenario.scale
    d = scenario.domain
    fig = plt.figure(figsize=(7.0, 6.2))
    ax = fig.add_subplot(1, 1, 1, projection=proj)
    ax.set_extent([d.xmin * s, d.xmax * s, d.ymin * s, d.ymax * s], crs=proj)
    mesh = ax.pcolormesh(field["x"].values * s, field["y"].values * s, field.values, transform=proj,
                         cmap="Blues_r", vmin=0.0, vmax=1.0, shading="auto")
    fig.colorbar(mesh, ax=ax, shrink=0.7, label="sea-ice concentration (fraction)")
    for ob in scenario.obstacles:                      # polygons and circles alike
        ring = np.asarray(ob.to_shapely().exterior.coords) * s
        ax.fill(ring[:, 0], ring[:, 1], transform=proj, facecolor="0.8", edgecolor="0.6", lw=0.2)
    if cartopy_dir is not None:
        ax.add_feature(cfeature.NaturalEarthFeature("physical", "coastline", "50m"),
                       edgecolor="black", facecolor="none", lw=0.4)
    if scenario.graph is not None:
        v, e = scenario.graph.vertices * s, scenario.graph.edges
        for i, j in e:
            ax.plot(*v[[i, j]].T, color="0.45", lw=0.5, ls="--", transform=proj)
    ax.plot(*(scenario.test_points * s).T, "x", color="orange", ms=5, mew=1.2, transform=proj, label="test points")
    for m, r in routes.items():
        st = _style(m)
        path = np.asarray(r["path"]) * s
        lab = f"{st['label']}: J={r['objective']:.3g}" + ("" if r["feasible"] else " (infeasible)")
        ax.plot(*path.T, color=st["color"], lw=1.6, transform=proj, label=lab,
                ls="-" if r["feasible"] else ":")
        ax.plot(*(np.asarray(r["measurements"]) * s).T, ".", color=st["color"], ms=2.5, transform=proj)
    ax.plot(*(scenario.start * s), "^", color="black", ms=7, transform=proj, label="start")
    ax.plot(*(scenario.goal * s), "*", color="black", ms=9, transform=proj, label="goal")
    gl = ax.gridlines(draw_labels=True, lw=0.3, color="0.5", alpha=0.6)
    gl.top_labels = gl.right_labels = False
    ax.set_title(title or scenario.name)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=2, frameon=False)
    return save_figure(fig, stem)
