"""Maps and curves of the Arctic cruise report (each written as PDF and PNG).

Every map is drawn with cartopy in the scenario's projection (north polar
stereographic for the Arctic), with Natural Earth land and coastlines read
offline from ``cartopy_dir`` (cartopy's ``pre_existing_data_dir``) when given,
a labelled graticule and colour-blind-safe colour maps (cividis, viridis,
inferno; Okabe-Ito line colours). Fields are 2-D arrays on the planning grid
(cell-centre coordinates ``x``, ``y`` in planning units). The style is applied
inside each function (:func:`pipeline.reporting.figures.styled`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.scenario import Scenario
from .figures import _cartopy_projection, save_figure, styled
from .styles import method_style
from .tables import finite

__all__ = ["importance_map", "truth_map", "plan_map", "error_maps", "decomposition_map", "roadmap_map",
           "baselines_map", "sweep_figure", "summary_figure", "FIELD_CMAP", "IMPORTANCE_CMAP", "ERROR_CMAP"]

FIELD_CMAP = "cividis"
IMPORTANCE_CMAP = "viridis"
ERROR_CMAP = "inferno"
ONE_COLUMN = (3.5, 3.9)
TWO_COLUMN = (7.2, 3.9)


_LAND_CACHE: dict = {}


def _land_in_view(proj, extent, cartopy_dir: str, cfeature) -> dict:
    """Natural Earth 50m land and coastline north of 45 N, projected to ``proj`` and clipped to
    ``extent`` (x0, x1, y0, y1 in metres, padded by a tenth), once per process: every map of a
    stage shares them instead of re-projecting the world's coastlines at each draw."""
    key = (proj.proj4_init, tuple(round(float(v)) for v in extent), cartopy_dir)
    if key not in _LAND_CACHE:
        import cartopy.crs as ccrs
        import shapely.geometry as sg

        x0, x1, y0, y1 = extent
        px, py = 0.1 * (x1 - x0), 0.1 * (y1 - y0)
        box = sg.box(x0 - px, y0 - py, x1 + px, y1 + py)
        out = {}
        for name in ("land", "coastline"):
            kept = []
            for g in cfeature.NaturalEarthFeature("physical", name, "50m").geometries():
                if g.bounds[3] < 45.0:
                    continue
                pg = proj.project_geometry(g, ccrs.PlateCarree())
                if pg.is_empty or not pg.intersects(box):
                    continue
                pg = pg.intersection(box)
                if not pg.is_empty:
                    kept.append(pg)
            out[name] = kept
        _LAND_CACHE[key] = out
    return _LAND_CACHE[key]


def _map_axes(fig, pos, scenario: Scenario, cartopy_dir, left_labels: bool = True):
    """A map axes of the scenario's frame at subplot ``pos``; ``left_labels=False`` drops the
    latitude labels (panels side by side, whose labels would fall on the left neighbour)."""
    import cartopy
    import cartopy.feature as cfeature

    proj = _cartopy_projection(scenario.crs)
    ax = fig.add_subplot(*pos, projection=proj)
    s, d = scenario.scale, scenario.domain
    ax.set_extent([d.xmin * s, d.xmax * s, d.ymin * s, d.ymax * s], crs=proj)
    if cartopy_dir is not None:
        cartopy.config["pre_existing_data_dir"] = str(cartopy_dir)
        geoms = _land_in_view(proj, (d.xmin * s, d.xmax * s, d.ymin * s, d.ymax * s), str(cartopy_dir), cfeature)
        ax.add_geometries(geoms["land"], crs=proj, facecolor="0.88", edgecolor="none", zorder=0.5)
        ax.add_geometries(geoms["coastline"], crs=proj, edgecolor="0.2", facecolor="none", lw=0.35, zorder=3)
    import matplotlib.ticker as mticker

    gl = ax.gridlines(draw_labels=True, lw=0.3, color="0.45", alpha=0.6, x_inline=False, y_inline=False,
                      rotate_labels=False)
    gl.xlocator = mticker.FixedLocator(np.arange(-180, 181, 20))
    gl.ylocator = mticker.FixedLocator(np.arange(50, 90, 5))
    gl.top_labels = gl.right_labels = False
    gl.left_labels = bool(left_labels)
    gl.xlabel_style = gl.ylabel_style = {"size": 7}
    return ax, proj


def _field(ax, proj, scenario, x, y, values, **kw):
    s = scenario.scale
    return ax.pcolormesh(np.asarray(x) * s, np.asarray(y) * s, np.asarray(values, float), transform=proj,
                         shading="auto", zorder=1, rasterized=True, **kw)   # a PDF embeds the grid as an image


def _pieces(ax, proj, scenario, **kw):
    from matplotlib.collections import PolyCollection

    s = scenario.scale
    rings = [np.asarray(o.to_shapely().exterior.coords) * s for o in scenario.obstacles]
    style = {"facecolor": "0.72", "edgecolor": "0.45", "lw": 0.15, "zorder": 2}
    style.update(kw)
    ax.add_collection(PolyCollection(rings, transform=proj, **style))


def _points(ax, proj, scenario, pts, *args, **kw):
    p = np.asarray(pts, float).reshape(-1, 2) * scenario.scale
    ax.plot(p[:, 0], p[:, 1], *args, transform=proj, **kw)


def _ends(ax, proj, scenario):
    _points(ax, proj, scenario, scenario.start, "^", color="black", mec="white", ms=7, zorder=7, label="start")
    _points(ax, proj, scenario, scenario.goal, "*", color="black", mec="white", ms=10, zorder=7, label="goal")


def _colorbar(fig, mesh, ax, label, **kw):
    cb = fig.colorbar(mesh, ax=ax, orientation="horizontal", pad=0.09, fraction=0.05, shrink=0.9, **kw)
    cb.set_label(label)
    return cb


def _legend(ax, ncol=2):
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.30), ncol=ncol, frameon=False, fontsize=7)


@styled
def importance_map(scenario: Scenario, x, y, importance, stem: str | Path, *, cartopy_dir=None,
                   title: str = "Importance field and test points") -> list[Path]:
    """(a) The importance field with the test points."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=ONE_COLUMN)
    ax, proj = _map_axes(fig, (1, 1, 1), scenario, cartopy_dir)
    m = _field(ax, proj, scenario, x, y, importance, cmap=IMPORTANCE_CMAP, vmin=0.0)
    _points(ax, proj, scenario, scenario.test_points, "x", color="#E69F00", ms=4, mew=1.1, zorder=6,
            label=f"test points ({len(scenario.test_points)})")
    _ends(ax, proj, scenario)
    _colorbar(fig, m, ax, "importance I (relative, dimensionless)")
    ax.set_title(title)
    _legend(ax, 3)
    return save_figure(fig, stem)


@styled
def truth_map(scenario: Scenario, x, y, truth, stem: str | Path, *, cartopy_dir=None,
              title: str = "") -> list[Path]:
    """(b) The truth field (sea-ice concentration), titled with product and date."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=ONE_COLUMN)
    ax, proj = _map_axes(fig, (1, 1, 1), scenario, cartopy_dir)
    m = _field(ax, proj, scenario, x, y, truth, cmap=FIELD_CMAP, vmin=0.0, vmax=1.0)
    _colorbar(fig, m, ax, "sea-ice concentration (fraction, 0-1)")
    ax.set_title(title or "truth field")
    return save_figure(fig, stem)


@styled
def plan_map(scenario: Scenario, route: dict, x, y, mean, stem: str | Path, *, cartopy_dir=None,
             title: str = "") -> list[Path]:
    """(c, d) A plan over the GP posterior mean, with land pieces, test points and stations."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=ONE_COLUMN)
    ax, proj = _map_axes(fig, (1, 1, 1), scenario, cartopy_dir)
    m = _field(ax, proj, scenario, x, y, mean, cmap=FIELD_CMAP, vmin=0.0, vmax=1.0)
    _pieces(ax, proj, scenario)
    st = method_style(route["method"])
    _points(ax, proj, scenario, route["path"], st.linestyle, color=st.color, lw=1.6, zorder=5,
            label=f"{st.label} ({route['length'] * scenario.scale / 1e3:.0f} km)")
    _points(ax, proj, scenario, route["measurements"], "o", color="white", mec=st.color, ms=2.8, mew=0.8,
            zorder=6, label=f"stations ({len(route['measurements'])})")
    _points(ax, proj, scenario, scenario.test_points, "x", color="#E69F00", ms=4, mew=1.1, zorder=6,
            label="test points")
    _ends(ax, proj, scenario)
    _colorbar(fig, m, ax, "GP posterior mean, sea-ice concentration (fraction)")
    ax.set_title(title)
    _legend(ax, 2)
    return save_figure(fig, stem)


@styled
def error_maps(scenario: Scenario, x, y, panels: list[tuple[str, np.ndarray]], stem: str | Path, *,
               cartopy_dir=None) -> list[Path]:
    """(e, f) Importance-weighted squared-error maps on one shared colour scale.

    ``panels`` are ``(title, I~ (mu - f)^2 on the grid)``; the colour scale runs
    from 0 to the largest 99.5th percentile of the panels (values above it
    saturate, shown by the colour bar's arrow).
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(TWO_COLUMN[0], TWO_COLUMN[1] * 1.05))
    vals = np.concatenate([np.asarray(v, float)[np.isfinite(v)] for _, v in panels])
    vmax = float(np.percentile(vals, 99.5)) if vals.size else 1.0
    vmax = vmax if vmax > 0 else 1.0
    exp = int(np.floor(np.log10(vmax)))
    panels = [(t, np.asarray(v, float) / 10.0 ** exp) for t, v in panels]
    vmax /= 10.0 ** exp
    axes, mesh = [], None
    for i, (title, v) in enumerate(panels):
        ax, proj = _map_axes(fig, (1, len(panels), i + 1), scenario, cartopy_dir, left_labels=i == 0)
        mesh = _field(ax, proj, scenario, x, y, v, cmap=ERROR_CMAP, vmin=0.0, vmax=vmax)
        _pieces(ax, proj, scenario, facecolor="none", edgecolor="0.6", lw=0.1)
        ax.set_title(title, fontsize="small")     # two short lines: the panels sit side by side
        axes.append(ax)
    cb = fig.colorbar(mesh, ax=axes, orientation="horizontal", pad=0.08, fraction=0.05, shrink=0.7,
                      extend="max")
    cb.set_label(r"importance-weighted squared error $\tilde I\,(\mu - f)^2$ ($10^{%d}$ fraction$^2$)" % exp)
    return save_figure(fig, stem)


@styled
def decomposition_map(scenario: Scenario, stem: str | Path, *, cartopy_dir=None,
                      paper_count: int | None = None) -> list[Path]:
    """The convex decomposition of the land, titled with its piece count."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    fig = plt.figure(figsize=ONE_COLUMN)
    ax, proj = _map_axes(fig, (1, 1, 1), scenario, cartopy_dir)
    s = scenario.scale
    rings = [np.asarray(o.to_shapely().exterior.coords) * s for o in scenario.obstacles]
    colours = ["#56B4E9", "#E69F00", "#009E73", "#F0E442", "#CC79A7", "#0072B2"]
    ax.add_collection(PolyCollection(rings, transform=proj, facecolors=[colours[i % 6] for i in range(len(rings))],
                                     edgecolors="0.25", lw=0.15, alpha=0.8, zorder=2))
    paper = f" (paper: {paper_count})" if paper_count else ""
    ax.set_title(f"Convex decomposition: {len(rings)} pieces{paper}")
    return save_figure(fig, stem)


@styled
def roadmap_map(scenario: Scenario, graph_route: dict | None, stem: str | Path, *, cartopy_dir=None,
                title: str = "Roadmap and optimal graph path") -> list[Path]:
    """The roadmap (vertices and edges) with the optimal graph path."""
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=ONE_COLUMN)
    ax, proj = _map_axes(fig, (1, 1, 1), scenario, cartopy_dir)
    _pieces(ax, proj, scenario, facecolor="0.8", edgecolor="0.6")
    s = scenario.scale
    if scenario.graph is not None:
        v, e = scenario.graph.vertices * s, scenario.graph.edges
        for k, (i, j) in enumerate(e):
            ax.plot(*v[[i, j]].T, color="0.35", lw=0.6, ls="--", transform=proj, zorder=3,
                    label="roadmap edges" if k == 0 else None)
        ax.plot(*v.T, "o", color="0.2", ms=2.5, transform=proj, zorder=4,
                label=f"roadmap vertices ({len(v)})")
    if graph_route is not None:
        st = method_style("graph")
        _points(ax, proj, scenario, graph_route["path"], st.linestyle, color=st.color, lw=1.8, zorder=5,
                label=f"optimal graph path ({graph_route['length'] * s / 1e3:.0f} km)")
    _ends(ax, proj, scenario)
    ax.set_title(title)
    _legend(ax, 2)
    return save_figure(fig, stem)


@styled
def baselines_map(scenario: Scenario, panels: list[tuple[str, dict[str, dict]]], stem: str | Path, *,
                  cartopy_dir=None) -> list[Path]:
    """Baseline routes, one panel per budget; infeasible routes dashed, labelled with the verifier's reason.

    ``panels`` are ``(title, {method: route})``.
    """
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(TWO_COLUMN[0], TWO_COLUMN[1] * 1.15))
    for i, (title, routes) in enumerate(panels):
        ax, proj = _map_axes(fig, (1, len(panels), i + 1), scenario, cartopy_dir, left_labels=i == 0)
        _pieces(ax, proj, scenario)
        for m, r in routes.items():
            st = method_style(m)
            why = ", ".join((r.get("verification") or {}).get("violations", [])) or "?"
            lab = st.label + ("" if r["feasible"] else f" (infeasible: {why})")
            _points(ax, proj, scenario, r["path"], st.linestyle if r["feasible"] else "--", color=st.color, lw=1.4,
                    zorder=5, label=lab)
        _points(ax, proj, scenario, scenario.test_points, "x", color="#E69F00", ms=3.5, mew=1.0, zorder=6,
                label="test points")
        _ends(ax, proj, scenario)
        ax.set_title(title)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.30), ncol=1, frameon=False, fontsize=6.5)
    return save_figure(fig, stem)


@styled
def sweep_figure(rows: list[dict], stem: str | Path, *, methods: list[str] | None = None) -> list[Path]:
    """Weighted RMSE and J against the budget (km); infeasible routes as hollow markers.

    ``rows`` have ``method``, ``budget_km``, ``weighted_rmse``, ``objective`` and ``feasible``.
    """
    import matplotlib.pyplot as plt

    methods = methods or list(dict.fromkeys(r["method"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(TWO_COLUMN[0], 2.8))
    for key, ax, ylabel in (("weighted_rmse", axes[0], "importance-weighted RMSE (fraction)"),
                            ("objective", axes[1], "J = posterior trace at test points (fraction$^2$)")):
        for m in methods:
            rs = sorted((r for r in rows if r["method"] == m and finite(r.get(key))),
                        key=lambda r: r["budget_km"])
            if not rs:
                continue
            st = method_style(m)
            b = np.array([r["budget_km"] for r in rs])
            v = np.array([r[key] for r in rs])
            ok = np.array([bool(r["feasible"]) for r in rs])
            ax.plot(b, v, st.linestyle, color=st.color, lw=1.3, label=st.label)
            ax.plot(b[ok], v[ok], st.marker, color=st.color, ms=4)
            if (~ok).any():
                ax.plot(b[~ok], v[~ok], st.marker, mfc="none", mec=st.color, ms=5, label=f"{st.label} (infeasible)")
        ax.set_xlabel("budget (km)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(frameon=False)
    fig.tight_layout()
    return save_figure(fig, stem)


@styled
def summary_figure(case_results: dict, stem: str | Path) -> list[Path]:
    """Weighted RMSE per case and setting: the prior-only map, graph-only and the best hierarchical
    variant at the low and the high budget, with the 95% intervals over the simulated cruises.

    ``case_results`` maps a case to its ``arctic_plan`` metrics. One panel per case (the scales of
    the cases differ by an order of magnitude).
    """
    import matplotlib.pyplot as plt

    from .arctic_tables import best_variant

    cases = list(case_results)
    fig, axes = plt.subplots(1, len(cases), figsize=(TWO_COLUMN[0], 2.9), squeeze=False)
    for ax, case in zip(axes[0], cases):
        res = case_results[case]
        settings = list(res["settings"])
        ax.axhline(res["prior_weighted_rmse"], color="0.4", lw=1.0, ls=":", label="prior-only map")
        width = 0.8 / 4
        for i, st in enumerate(settings):
            for j, (b, level) in enumerate(((res["low_budget"], "low"), (res["high_budget"], "high"))):
                plans = res["settings"][st]["plans"].get(b, {})
                best = best_variant(plans)
                for k, m in enumerate(("graph", best)):
                    r = plans.get(m) if m else None
                    if not r or "cruises" not in r:
                        continue
                    c = r["cruises"]
                    x = i + (2 * j + k - 1.5) * width
                    sty = method_style(m)
                    ax.errorbar([x], [c["weighted_rmse"]],
                                yerr=[[c["weighted_rmse"] - c["weighted_rmse_ci_low"]],
                                      [c["weighted_rmse_ci_high"] - c["weighted_rmse"]]],
                                fmt="o" if level == "high" else "s", color=sty.color, ms=4, capsize=2,
                                mfc=sty.color if level == "high" else "white",
                                label=f"{'graph only' if m == 'graph' else 'best hierarchical'}, {level} budget"
                                if i == 0 else None)
        ax.set_xticks(range(len(settings)))
        ax.set_xticklabels(settings)
        ax.set_title(res["label"], fontsize=7.5)
        ax.set_ylabel("weighted RMSE (fraction)" if ax is axes[0][0] else "")
        ax.grid(alpha=0.3, axis="y")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False, fontsize=7, bbox_to_anchor=(0.5, -0.08))
    fig.tight_layout()
    return save_figure(fig, stem)
