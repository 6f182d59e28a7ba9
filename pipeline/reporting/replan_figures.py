"""Figures of the replanning experiment (PDF + PNG)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .figures import plt, save_figure

__all__ = ["replan_curve", "replan_map"]


def replan_curve(rows: list[dict], stem: str | Path, title: str = "") -> list[Path]:
    """Weighted RMSE after each leg: adaptive (replanned) vs the non-adaptive plan."""
    n = [r["stations"] for r in rows]
    fig, ax = plt.subplots(figsize=(4.6, 3.0))
    ax.plot(n, [r["wrmse_nonadaptive"] for r in rows], "o--", color="#1f77b4", label="non-adaptive plan")
    ax.plot(n, [r["wrmse_replanned"] for r in rows], "s-", color="#d62728", label="replanned after each leg")
    ax.set_xlabel("stations measured")
    ax.set_ylabel("importance-weighted RMSE")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return save_figure(fig, stem)


def replan_map(scenario, plans: list[dict], track: np.ndarray, stations: np.ndarray, initial: dict,
               stem: str | Path, title: str = "") -> list[Path]:
    """Land/ice pieces, every intermediate plan (thin), the non-adaptive plan and the executed track."""
    fig, ax = plt.subplots(figsize=(6.0, 5.6))
    for ob in scenario.obstacles:
        ax.add_patch(plt.Polygon(ob.vertices, closed=True, color="0.7", lw=0))
    cmap = plt.get_cmap("viridis")
    for i, p in enumerate(plans[1:], 1):
        q = np.asarray(p["path"])
        ax.plot(*q.T, lw=0.7, color=cmap(i / max(1, len(plans))), alpha=0.8, label=f"plan {i}" if i < 8 else None)
    ax.plot(*np.asarray(initial["path"]).T, "--", color="#1f77b4", lw=1.0, label="non-adaptive plan")
    ax.plot(*np.asarray(track).T, "-", color="#d62728", lw=1.6, label="executed track")
    ax.plot(*np.asarray(stations).T, ".", color="#d62728", ms=3)
    ax.plot(*scenario.test_points.T, "x", color="orange", ms=3, label="test points")
    ax.plot(*scenario.start, "g^", ms=6)
    ax.plot(*scenario.goal, "ks", ms=5)
    d = scenario.domain
    ax.set_xlim(d.xmin, d.xmax)
    ax.set_ylim(d.ymin, d.ymax)
    ax.set_aspect("equal")
    ax.legend(loc="lower left", fontsize=6)
    ax.set_title(title)
    return save_figure(fig, stem)
