"""Peer methods from other libraries (optional extra ``[peers]``).

``sgptools``: SGP-Tools' ``ContinuousSGP`` (Jakkala & Akella) with its tutorial
defaults: ``num_waypoints`` waypoints, an initial tour from k-means centres of
the objective points ordered by its TSP helper (start and goal as end nodes),
L-BFGS over all waypoints jointly on the SGP ELBO, and the soft distance budget
of its ``IPPTransform`` (penalty, not a hard constraint). The first waypoint is
fixed to the start (``Xu_fixed``) and the last one pinned to the goal (a
transform that overwrites it before every expansion). The scenario's kernel
(SE, lengthscale, variance) and noise are frozen. It knows nothing of
obstacles, so on cluttered maps its routes are expected to fail verification;
they are scored and verified like every other method's and never hidden.
"""
from __future__ import annotations

import time

import numpy as np

from ..core.routes import PlanResult
from ..core.scenario import Scenario
from .graph_stage import PlanningError
from .params import PlannerParams

__all__ = ["plan_sgptools"]



def plan_sgptools(scenario: Scenario, params: PlannerParams) -> PlanResult:
    """The ``sgptools`` peer method (see the module docstring)."""
    try:
        import gpflow
        import tensorflow as tf
        from sgptools.core.transformations import IPPTransform
        from sgptools.methods import ContinuousSGP
        from sgptools.utils.misc import get_inducing_pts
        from sgptools.utils.tsp import run_tsp
    except ImportError as exc:
        raise PlanningError("method 'sgptools' needs the optional extra: pip install -e \".[peers]\" "
                            f"(sgptools==2.0.7; import failed: {exc})") from None

    cfg = params.sgptools
    n_wp = cfg.num_waypoints
    np.random.seed(cfg.seed)
    tf.random.set_seed(cfg.seed)
    start = np.asarray(scenario.start, float)
    goal = np.asarray(scenario.goal, float)
    x_obj = np.asarray(scenario.test_points, float)

    class GoalPinnedIPPTransform(IPPTransform):
        """IPPTransform whose last waypoint is always the goal."""

        def expand(self, Xu, expand_sensor_model=True, **kw):
            xu = tf.reshape(Xu, (self.num_robots, -1, self.num_dim))
            g = tf.constant(goal.reshape(1, 1, 2), dtype=xu.dtype)
            xu = tf.reshape(tf.concat([xu[:, :-1], g], axis=1), (-1, self.num_dim))
            return super().expand(xu, expand_sensor_model=expand_sensor_model, **kw)

    t0 = time.perf_counter()
    centres = get_inducing_pts(x_obj, n_wp - 2, seed=cfg.seed)
    try:
        paths, _ = run_tsp(centres, start_nodes=start[None], end_nodes=goal[None], resample=n_wp)
        x_init = np.asarray(paths[0], float).reshape(n_wp, 2)
    except Exception:   # noqa: BLE001 - OR-Tools failure: the straight line as the initial tour
        x_init = np.linspace(start, goal, n_wp)
    x_init[0], x_init[-1] = start, goal
    t_init = time.perf_counter() - t0
    kernel = gpflow.kernels.SquaredExponential(lengthscales=scenario.kernel.lengthscale,
                                               variance=scenario.kernel.variance)
    gpflow.set_trainable(kernel, False)
    transform = GoalPinnedIPPTransform(sampling_rate=cfg.sampling_rate,
                                       constraint_weight=cfg.constraint_weight,
                                       distance_budget=float(scenario.budget), Xu_fixed=start.reshape(1, 1, 2))
    method = ContinuousSGP(n_wp, x_obj, kernel, float(scenario.kernel.noise_variance),
                           transform=transform, X_init=x_init.copy())
    sol = np.asarray(method.optimize(max_steps=cfg.max_steps), float).reshape(-1, 2)
    sol[0], sol[-1] = start, goal
    # clip into the domain (the peer has no domain bounds); obstacles are left to the verifier
    d = scenario.domain
    sol[:, 0] = np.clip(sol[:, 0], d.xmin, d.xmax)
    sol[:, 1] = np.clip(sol[:, 1], d.ymin, d.ymax)
    length = float(np.sum(np.linalg.norm(np.diff(sol, axis=0), axis=1)))
    stages = {"sgptools": {"num_waypoints": n_wp, "sampling_rate": cfg.sampling_rate,
                           "max_steps": cfg.max_steps, "initial_tour": x_init.tolist(),
                           "initial_tour_s": t_init, "length_before_verification": length,
                           "soft_budget": True}}
    return PlanResult(path=sol, status="sgptools", stages=stages)
