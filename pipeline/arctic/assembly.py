"""Assembly of an Arctic scenario from the frame, land pieces, roadmap, GP fit and test points (pure)."""
from __future__ import annotations

import numpy as np

from ..core.graph import Graph, adjacency, path_length, shortest_path
from .frame import PlanningFrame
from .params import ArcticError, ScenarioAssemblyParams

__all__ = ["build_scenario"]


def build_scenario(frame: PlanningFrame, pieces, roadmap: dict, gp: dict, test_points: np.ndarray,
                   sp: ScenarioAssemblyParams, meta: dict, *, sampling: dict, name: str,
                   test_weights: np.ndarray | None = None):
    """Assemble and validate the Arctic :class:`~pipeline.core.scenario.Scenario`.

    ``roadmap`` is the roadmap.json mapping (vertices, edges; start 0, goal
    1); the budget is ``budget_factor`` x the shortest roadmap path.
    ``sampling`` is ``{"n_measurements": n}`` or ``{"measurement_spacing": s}``;
    ``test_weights`` (m,) weight the test points in the objective (None: the
    plain trace).
    """
    from ..core.scenario import scenario_from_dict

    v = np.asarray(roadmap["vertices"], float)
    e = np.asarray(roadmap["edges"], int)
    graph = Graph(v, e)
    length = path_length(adjacency(graph), shortest_path(graph, 0, 1))
    factor = sp.budget_factor
    if factor < 1.0:
        raise ArcticError(f"arctic.scenario.budget_factor must be >= 1, got {factor}")
    x0, y0, x1, y1 = frame.rect
    d = {
        "name": name,
        "domain": {"xmin": x0, "xmax": x1, "ymin": y0, "ymax": y1},
        "obstacles": [{"type": "polygon", "vertices": np.asarray(p, float).tolist()} for p in pieces],
        "graph": {"vertices": v.tolist(), "edges": e.tolist()},
        "kernel": {"lengthscale": float(gp["lengthscale"]), "variance": float(gp["variance"]),
                   "noise_variance": float(gp["noise_variance"])},
        "test_points": np.asarray(test_points, float).tolist(),
        "start": v[0].tolist(),
        "goal": v[1].tolist(),
        "budget": float(factor * length),
        **sampling,
        **({} if test_weights is None else {"test_weights": np.asarray(test_weights, float).tolist()}),
        "crs": frame.proj4(),
        "scale": float(frame.scale),
        "meta": {**meta, "shortest_path_length": length, "budget_factor": factor,
                 "start_index": 0, "goal_index": 1, "piece_count": len(pieces)},
    }
    from ..core.scenario import ScenarioError

    try:
        return scenario_from_dict(d)
    except ScenarioError as exc:
        raise ArcticError(f"the assembled Arctic scenario is invalid: {exc}") from None
