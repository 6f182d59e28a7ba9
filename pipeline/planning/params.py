"""Typed parameters of the planning methods (the ``graph``, ``allocation``,
``refinement``, ``direct_ipopt`` and ``cmaes`` sections of params.yaml).

These models are the one source of truth for the planners' defaults;
``params.yaml`` repeats them (a test checks that the two agree). Planning
functions take a :class:`PlannerParams` (or one of its sections) that has
already been validated, and never cast or check a value again.
"""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from ..core.config import MAX_SOLVER_ITER, MAX_TIME_LIMIT_S, Float, Int, StrictModel, check_rule

__all__ = ["MethodName", "GraphParams", "AllocationParams", "RefinementParams", "CoupledParams", "PolishParams",
           "SgptoolsParams", "DirectIpoptParams", "CmaesParams", "DirectIpoptWarmParams",
           "CmaesWarmParams", "PlannerParams"]

#: The planning methods: the names of :data:`pipeline.planning.methods.METHODS` (a test checks they agree).
MethodName = Literal["hierarchical", "hierarchical_coupled", "hierarchical_polish", "graph", "direct_ipopt",
                     "cmaes", "direct_ipopt_warm", "cmaes_warm", "hierarchical_no_allocation",
                     "hierarchical_no_pruning", "hierarchical_no_graph", "sgptools"]


# --------------------------------------------------------------------------- rules of params that cannot work
# Checked when params are read (a model validator per section, kept apart from the fields):
# a value no solver can use is a bad-input error naming the key, never a failed solve that
# falls back to another route.

_SPLINE_RULE = "must be < {n} = {v} (a clamped B-spline of degree p needs at least p + 1 control points)"


def _check_iter(key: str, v: int) -> None:
    check_rule(v <= MAX_SOLVER_ITER, key, v, f"must be <= {MAX_SOLVER_ITER} (iteration counts are bounded)")


def _check_time(key: str, v) -> None:
    if v is not None:
        check_rule(v <= MAX_TIME_LIMIT_S, key, v, f"must be <= {MAX_TIME_LIMIT_S:g} s (one week)")


def _check_tol(key: str, v: float) -> None:
    check_rule(v < 1, key, v, "must be < 1 (a convergence tolerance)")


def _check_spline(degree: int, n_control: int, n_key: str = "n_control") -> None:
    check_rule(degree < n_control, "degree", degree, _SPLINE_RULE.format(n=n_key, v=n_control))


class GraphParams(StrictModel):
    """Stage (i): the globally optimal graph path."""

    #: ``bnb`` (exact branch-and-bound: a beam-search incumbent, then depth first; anytime),
    #: ``bnb_dfs`` (depth-first branch-and-bound from the shortest path) or ``miqp``
    #: (cvxpy + SCIP, Dutta et al.).
    method: Literal["bnb", "bnb_dfs", "miqp"] = "bnb"
    #: wall-clock limit of the graph search (s); the best path so far is returned with its gap.
    time_limit_s: Float = Field(60.0, gt=0)
    #: at most this many search nodes (branch-and-bound: explored nodes; miqp: SCIP's nodes),
    #: the same way; unlike the time limit it stops at the same path on any machine (null: none).
    #: 40,000: 20-43 s on a 50- to 200-vertex roadmap on the project's 2-core machine, so the clock
    #: is only a safety net there (on a machine over about 1.5x slower it binds first); every
    #: default-run graph stage proves its optimum within 11,300 nodes (docs/scaling.md).
    node_limit: Optional[Int] = Field(40_000, ge=1)
    #: start/goal must lie within this distance of a graph vertex (planning units).
    snap_tol: Float = Field(1e-6, ge=0)
    #: the graph stage plans within budget_fraction * B (at least the shortest path), leaving
    #: the rest for allocation and refinement; 1.0 is the paper's choice.
    budget_fraction: Float = Field(0.8, gt=0, le=1)


    @model_validator(mode="after")
    def _rules(self):
        _check_time("time_limit_s", self.time_limit_s)
        return self


class AllocationParams(StrictModel):
    """Stage (ii): the smooth max-coverage split of the budget across the path's edges."""

    #: kernel tolerance eps = eps_rel * s2, in (0, 1) so one value serves any kernel variance.
    eps_rel: Float = Field(0.01, gt=0, lt=1)
    #: sharpness of the smooth max-coverage (log-sum-exp) surrogate.
    alpha: Float = Field(10.0, gt=0)
    max_iter: Int = Field(500, ge=1)
    #: ``nlp``: the paper's max-coverage NLP; ``edge_length``: the budget split in proportion to
    #: the edge lengths (the ablation ``hierarchical_no_allocation``).
    mode: Literal["nlp", "edge_length"] = "nlp"
    #: an edge's budget is at most this many times its length (null: no cap). The coverage model
    #: rewards one huge ellipse over many modest ones, but a spline segment of a few control points
    #: cannot use a budget many times its chord, so without a cap the slack of a long route can
    #: pile up on one edge and go unused.
    max_stretch: Optional[Float] = Field(None, ge=1)


    @model_validator(mode="after")
    def _rules(self):
        _check_iter("max_iter", self.max_iter)
        return self


class RefinementParams(StrictModel):
    """Stage (iii): each edge as a clamped B-spline (CasADi + IPOPT)."""

    degree: Int = Field(3, ge=1, le=5)
    n_control: Int = Field(5, ge=2, le=64)
    #: ``proportional``: N_e = max(n_min_samples, round(f n_measurements L_e / sum L)); ``fixed``: n_samples.
    samples: Literal["proportional", "fixed"] = "proportional"
    sample_fraction: Float = Field(1.0, gt=0)
    n_samples: Int = Field(20, ge=1, le=10_000)
    n_min_samples: Int = Field(4, ge=1, le=10_000)
    n_max_samples: Int = Field(8, ge=1, le=10_000)
    #: obstacle-check samples per segment.
    n_obs: Int = Field(40, ge=2, le=10_000)
    n_length: Int = Field(200, ge=2, le=100_000)
    #: clearance kept from every obstacle (planning units).
    clearance: Float = Field(1e-3, ge=0)
    collision_retries: Int = Field(2, ge=0, le=10)
    #: a collision retry (and each of the polish's attempts after a collision) multiplies the
    #: clearance by this. 3 with two retries chosen on the tuning split and two dense-clutter
    #: instances not reported (benchmarks/tune_clearance.md); 10 with one before, whose 0.1 at
    #: the polish's third attempt is wider than the gaps between the obstacles of dense clutter.
    retry_clearance_factor: Float = Field(3.0, ge=1)
    lse_sharpness: Float = Field(30.0, gt=0)
    polygon_form: Literal["lse", "max"] = "lse"
    #: ``softmin``: one smooth-minimum constraint per obstacle; ``samples``: one per (sample, obstacle).
    obstacle_form: Literal["softmin", "samples"] = "softmin"
    #: gamma = softmin_sharpness / kernel lengthscale.
    softmin_sharpness: Float = Field(300.0, gt=0)
    backend: Literal["composed", "mx", "sx"] = "composed"
    length_form: Literal["energy", "polyline"] = "energy"
    #: the NLP bounds a segment's length by L_e (1 - length_rtol): a planner margin that keeps the
    #: solver's constraint tolerance inside L_e (the dense check then compares with L_e itself);
    #: not the verifier's budget tolerance (pipeline.core.evaluation.LENGTH_RTOL).
    length_rtol: Float = Field(1e-7, ge=0, lt=0.1)
    min_slack: Float = Field(1e-6, ge=0)
    hessian: Literal["limited-memory", "exact"] = "limited-memory"
    #: IPOPT limited_memory_max_history (IPOPT's default: 6).
    lbfgs_history: Int = Field(4, ge=1, le=100)
    #: IPOPT's barrier-parameter strategy and initial barrier parameter of a segment solve.
    mu_strategy: Literal["monotone", "adaptive"] = "adaptive"
    mu_init: Float = Field(0.1, gt=0)
    #: IPOPT's mu_oracle, how the adaptive strategy picks the next barrier parameter. loqo (IPOPT's
    #: default is quality-function, which searches over several trial steps per iteration) chosen on
    #: the tuning split (benchmarks/tune_mu_oracle.md).
    mu_oracle: Literal["quality-function", "probing", "loqo"] = "loqo"
    tol: Float = Field(1e-4, gt=0)
    max_iter: Int = Field(200, ge=1)
    n_jobs: Int = Field(1, ge=1, le=64)
    prune: bool = True
    # no wasted budget: retries before a straight-edge fallback, redistribution afterwards
    #: a retry checks obstacles at n_obs * retry_obs_factor samples.
    retry_obs_factor: Int = Field(2, ge=1, le=20)
    #: retries from an initial guess bent toward poorly covered test points.
    bent_retries: Int = Field(1, ge=0, le=10)
    #: a last retry with a 3% shorter NLP length bound.
    shorter_retry: Int = Field(1, ge=0, le=10)
    #: an attempt whose dense polyline came out longer than the segment's budget (a raised NLP
    #: bound, e.g. a redistribution re-solve's, that the energy form over-used) is retried at once
    #: from its own solution with the bound scaled by (budget / length)^2 (up to this many times;
    #: 0: the next attempt of the usual order, the finer obstacle check, which keeps the bound).
    rescale_retries: Int = Field(1, ge=0, le=5)
    #: rounds of handing unused budget to segments that can use it (tuned on the tuning split: 1/2/3).
    redistribute_rounds: Int = Field(3, ge=0, le=20)
    #: after a rejected round the next one offers this fraction of what the rejected round
    #: offered (a backtracking step: a round that hands out too much at once, e.g. at a budget far
    #: above the graph path's length, is retried smaller); 0: the first rejected round ends the
    #: redistribution.
    redistribute_backtrack: Float = Field(0.0, ge=0, lt=1)
    #: redistribute while more than this fraction of B is unused.
    redistribute_min_fraction: Float = Field(0.005, ge=0, lt=1)
    #: a redistribution re-solve starts from the segment's last IPOPT primal-dual point.
    redistribute_warm: bool = True
    #: a re-solve (redistribution, coupled sweeps) of a segment whose last solve needed a retry
    #: (so its first attempt, the coarse obstacle check, had failed) starts at the finer obstacle
    #: check, warm-started there, instead of repeating the coarse attempt first (tuning split:
    #: hierarchical runtime x0.89 at J x0.996; benchmarks/tune_resolve.md).
    resolve_fine_first: bool = True
    #: a redistribution re-solve of a curved segment that fails its warm attempt and the finer
    #: obstacle check also tries the shorter bound from a straight start (cold); false: it keeps
    #: its curve, which is feasible for its old budget (tuning split, with resolve_fine_first:
    #: hierarchical runtime x0.77 at J x1.003, polish J x0.964; benchmarks/tune_resolve.md).
    redistribute_cold_retries: bool = False
    #: a redistribution round re-solves only the segments whose share of the unused budget is
    #: at least this fraction of their length (the others keep their curves, and the rest share
    #: their part). The four rules rescale_retries, redistribute_min_share,
    #: redistribute_inactive_tol and redistribute_weights were chosen together on the tuning split
    #: (benchmarks/tune_redistribution.md): hierarchical CPU x0.61 at J x0.996, coupled x0.66 at
    #: J x0.971, polish x0.88 at J x1.009 (min_share 0.1: x0.50 at J x1.050).
    redistribute_min_share: Float = Field(0.05, ge=0)
    #: a curved segment whose length bound's multiplier (IPOPT's, from its last solve: the
    #: marginal value of budget to its NLP) is at most this fraction of the largest among the
    #: receiving segments gets no share of a round: its bound is slack, so more budget would not
    #: move its curve, and its share goes to the others; null: every segment receives.
    redistribute_inactive_tol: Optional[Float] = Field(0.1, ge=0, lt=1)
    #: a round's shares in proportion to the segments' allocations, or to those times their
    #: length multipliers ("multiplier": more to the segments whose NLP gains most per unit).
    redistribute_weights: Literal["allocation", "multiplier"] = "multiplier"
    #: whether redistribution also hands unused budget to the segments the allocation left
    #: straight (no slack), all in proportion to their lengths: "underway" (only when the
    #: count of measurements follows the route's length, so more length is more samples;
    #: chosen on the three Arctic cases' underway settings at both budgets: J lower on 5 of 6,
    #: by up to 8.4%, higher on 1 by 0.2%), "never" or "always".
    redistribute_straight: Literal["never", "underway", "always"] = "underway"
    #: never return a route worse than the graph-only one.
    graph_safeguard: bool = True
    #: when B is at least this times the length of the chosen graph path, also plan for B / 2
    #: (recursively) and keep the route with the lower J (:mod:`pipeline.planning.ladder`;
    #: hierarchical, coupled and polish methods); null: off.
    budget_ladder: Optional[Float] = Field(3.0, ge=2)
    #: at most this many rungs below B: beyond, the ladder skips to the rungs nearest the graph
    #: path's length (B / L >= 3 x 2^4 = 48; none of the benchmarks' budgets comes near that).
    budget_ladder_rungs: Int = Field(4, ge=1, le=64)
    #: when the route falls back to a graph route (status graph_fallback) and graph.budget_fraction
    #: < 1, plan again with the fraction halfway to 1 (0.9, then 0.95, ...), at most this many times
    #: while the route still falls back, and keep the lowest J (:mod:`pipeline.planning.ladder`;
    #: hierarchical, coupled and polish methods); 0: off. 1: wherever a retry helped (tuning
    #: split, 2,000 obstacles, the large Arctic case) the first did; at 5,000 obstacles a second
    #: one also fell back, at the cost of another whole plan.
    fallback_fraction_retries: Int = Field(1, ge=0, le=5)
    #: node limit of the safeguard's full-budget graph search when graph.budget_fraction < 1
    #: (null: graph.node_limit), so that its route, used when it beats the refined one, is the
    #: same on any machine (20,000 nodes: about 4 s for the scaling benchmark's 30-vertex
    #: roadmap, where this search would need 101,000 to prove its optimum).
    graph_safeguard_node_limit: Optional[Int] = Field(20_000, ge=1)
    #: its wall-clock limit (s; null: graph.time_limit_s), a safety net behind the node limit;
    #: its best path so far is used on either limit.
    graph_safeguard_time_limit_s: Optional[Float] = Field(60.0, gt=0)
    #: extra control points per unit of ``L_e / |u - v| - 1`` (0: the paper's fixed count).
    extra_control_per_slack: Float = Field(0.0, ge=0)
    max_control: Int = Field(5, ge=2, le=64)
    #: coupled: other segments' samples within this many length scales of the ellipse enter the NLP.
    near_lengthscales: Float = Field(5.0, gt=0)
    #: at most this many obstacles per segment NLP: beyond it the curve is held in an
    #: edge-frame rectangle narrow enough to meet only that many (refinement.corridor_indices);
    #: null: the ellipse alone prunes
    max_kept_obstacles: Int | None = Field(128, ge=1, le=100_000)
    #: ... at most this many (nearest first); the rest only through constants.
    cond_slots: Int = Field(32, ge=1, le=1024)
    #: wall-clock limit of the whole refinement (s); segments not started by then keep
    #: their straight edge (reason ``time_limit``). null: no limit.
    time_limit_s: Optional[Float] = Field(None, ge=0)


    @model_validator(mode="after")
    def _rules(self):
        _check_spline(self.degree, self.n_control)
        check_rule(self.n_control <= self.max_control, "n_control", self.n_control,
                   f"must be <= max_control = {self.max_control}")
        check_rule(self.n_min_samples <= self.n_max_samples, "n_min_samples", self.n_min_samples,
                   f"must be <= n_max_samples = {self.n_max_samples}")
        _check_iter("max_iter", self.max_iter)
        _check_tol("tol", self.tol)
        _check_time("time_limit_s", self.time_limit_s)
        return self


class CoupledParams(StrictModel):
    """``hierarchical_coupled``: sweeps of segment NLPs conditioned on the other segments' samples."""

    max_sweeps: Int = Field(2, ge=1, le=50)
    #: stop when a sweep improves J by less than this fraction.
    rel_tol: Float = Field(0.005, ge=0, lt=1)
    n_max_samples: Int = Field(16, ge=1, le=10_000)
    max_iter: Int = Field(200, ge=1)
    #: refinement.redistribute_straight of the refinement the sweeps start from: "never" keeps
    #: the unused budget for the sweeps, which hand it to the segments where it lowers J
    #: (on the Arctic underway settings "underway" here made J worse on 3 of 6, by up to 7.6%).
    redistribute_straight: Literal["never", "underway", "always"] = "never"
    @model_validator(mode="after")
    def _rules(self):
        _check_iter("max_iter", self.max_iter)
        return self


class PolishParams(StrictModel):
    """``hierarchical_polish``: one joint NLP over all segments with the single budget."""

    #: objective samples of the joint NLP, at most the route's n_measurements (with as many as the
    #: measurements, the NLP's objective is the evaluator's). 60 chosen on the tuning split against
    #: direct_ipopt_warm (docs/benchmarks.md); fewer are faster and a coarser proxy.
    n_samples: Int = Field(60, ge=2, le=10_000)
    #: each segment keeps the obstacles of the ellipse of its current length plus this margin.
    margin: Float = Field(0.3, ge=0)
    #: ... plus unused_share times its length's share of the budget the route leaves unused,
    unused_share: Float = Field(2.0, ge=0)
    #: ... of which at most max_growth times the route's length counts (null: all of it). With a
    #: budget far above the route's length (1e9) every curve could otherwise take any length:
    #: each segment kept every obstacle at 16 x its samples and the polish ran for minutes.
    max_growth: Optional[Float] = Field(1.0, gt=0)
    #: 40 was as good on the tuning split at 0.61x the time, but lost on the large maps of the
    #: full-sizes scaling run (benchmarks/tune_polish_iters.md), so 150 stays.
    max_iter: Int = Field(150, ge=1)
    tol: Float = Field(1e-4, gt=0)
    #: on a collision, retry with clearance x refinement.retry_clearance_factor, and the colliding
    #: segments with refinement.retry_obs_factor x their obstacle samples.
    attempts: Int = Field(3, ge=1, le=20)
    #: route polished: ``coupled`` (the hierarchical_coupled sweeps first) or ``hierarchical``.
    start: Literal["coupled", "hierarchical"] = "hierarchical"
    #: the path's inner vertices (segment junctions) become variables, each in a box of
    #: half-width junction_step kernel lengthscales around its vertex (pruning stays exact).
    free_junctions: bool = True
    #: 3 and ``rounds`` 4 chosen on the tuning split once the NumPy objective made rounds cheap
    #: (benchmarks/tune_polish_rounds.md; 1 and 2 before).
    junction_step: Float = Field(3.0, ge=0)
    #: one control interval per control_spacing lengthscales of segment length (0: keep the
    #: refinement's control points), at most max_control points per segment.
    control_spacing: Float = Field(1.0, ge=0)
    max_control: Int = Field(12, ge=4, le=64)
    #: rebuild (re-prune around the new lengths) and re-solve while a round lowers J by
    #: at least rel_tol, at most rounds times.
    rounds: Int = Field(4, ge=1, le=20)
    rel_tol: Float = Field(0.01, ge=0)
    #: ``budget``: the energy bounds' sum is held below the budget left (always within B);
    #: ``start``: begin at the warm start's energy bounds, rescale after an overrun.
    bound: Literal["budget", "start"] = "budget"
    #: fewer objective samples than measurements: scale the noise variance by
    #: n_samples / n_measurements (each sample stands for that many measurements).
    density_noise: bool = True
    #: start ``hierarchical``: rounds of the refinement's budget redistribution before the
    #: polish (null: refinement.redistribute_rounds).
    redistribute_rounds: Optional[Int] = Field(1, ge=0, le=20)
    #: obstacle samples of a segment: at least refinement.n_obs, doubled until consecutive samples
    #: of its longest allowed curve are at most obs_spacing times the median width of its kept
    #: obstacles apart (at most 16 x n_obs; 0: n_obs). In dense clutter a chord between samples
    #: farther apart than an obstacle is wide can pass through it, and every attempt is rejected.
    obs_spacing: Float = Field(0.5, ge=0)
    #: a collision retry starts from the colliding solution instead of the warm start.
    warm_retry: bool = True
    #: an attempt that stops at max_iter with a segment over its margin (IPOPT's last iterate
    #: need not be feasible) is continued from that iterate while attempts remain (off: the
    #: round ends there).
    cap_retry: bool = True
    #: start ``hierarchical``: when a graph route of the safeguard (the graph-only route or the
    #: graph stage's own) scores a lower J than the refined start route, polish that graph route
    #: too (straight segments, junctions at its vertices) and keep the polished route of lower J;
    #: if neither polish is accepted, the refined route goes on as without this. In dense clutter
    #: the refinement can lose to the graph route and its polish stays above it; on open maps the
    #: refined start can still polish better (benchmarks/tune_graph_start.md).
    graph_start: bool = True
    #: an attempt rejected by the exact checks (collision between obstacle samples, a segment over
    #: its margin, outside the domain): try the points halfway, a quarter, ... (this many
    #: halvings) of the way from the warm start to it; the first that passes and lowers J is kept
    #: for the round if every attempt fails (the best over the attempts; 0: off). 4 chosen on the
    #: tuning split (benchmarks/tune_backtrack.md).
    backtrack: Int = Field(4, ge=0, le=20)
    #: an attempt rejected by those checks: also check every iterate_step-th of its IPOPT iterates
    #: (from the last back) the same way; the one of lowest J that passes is kept like a
    #: backtracked point (0: off). Off by default: on the tuning split 10 was neutral in J (5 lower,
    #: 5 higher, 38 equal) at 1.2x the time; arctic_plan turns it on (benchmarks/tune_iterates.md).
    iterate_step: Int = Field(0, ge=0, le=1000)


    @model_validator(mode="after")
    def _rules(self):
        _check_iter("max_iter", self.max_iter)
        _check_tol("tol", self.tol)
        return self


class SgptoolsParams(StrictModel):
    """Optional peer ``sgptools`` (pip install -e ".[peers]"): SGP-Tools' ContinuousSGP."""

    num_waypoints: Int = Field(15, ge=2, le=1000)
    sampling_rate: Int = Field(20, ge=2, le=1000)
    max_steps: Int = Field(500, ge=1)
    seed: Int = Field(0, ge=0)
    #: budget-constraint weight (the tutorial's 1.0 overran the budget by 8-70% on the tuning split).
    constraint_weight: Float = Field(100.0, gt=0)


    @model_validator(mode="after")
    def _rules(self):
        check_rule(self.max_steps <= 10 * MAX_SOLVER_ITER, "max_steps", self.max_steps,
                   f"must be <= {10 * MAX_SOLVER_ITER}")
        return self


class DirectIpoptParams(StrictModel):
    """Baseline: one B-spline for the whole route, solved by IPOPT."""

    n_control: Int = Field(14, ge=2, le=256)
    degree: Int = Field(3, ge=1, le=5)
    max_iter: Int = Field(1000, ge=1)
    #: objective samples; null: the scenario's n_measurements.
    n_samples: Optional[Int] = Field(None, ge=1, le=10_000)
    n_obs: Int = Field(200, ge=2, le=100_000)
    n_length: Int = Field(600, ge=2, le=100_000)
    clearance: Float = Field(0.025, ge=0)
    lse_sharpness: Float = Field(30.0, gt=0)
    polygon_form: Literal["lse", "max"] = "lse"
    length_form: Literal["energy", "polyline"] = "energy"
    #: the NLP bounds the route's length by B (1 - length_rtol), a planner margin (see refinement).
    length_rtol: Float = Field(1e-7, ge=0, lt=0.1)
    hessian: Literal["limited-memory", "exact"] = "limited-memory"
    backend: Literal["mx", "sx", "composed"] = "mx"
    #: ``softmin``: one smooth-minimum constraint per obstacle (as the refinement); ``samples``: one per sample.
    obstacle_form: Literal["softmin", "samples"] = "softmin"
    softmin_sharpness: Float = Field(300.0, gt=0)
    #: drop obstacles outside the start-goal ellipse E(s, g, B) (no route of length <= B reaches them).
    prune: bool = True
    #: wall-clock limit of one run (s, IPOPT max_wall_time); the hit is reported in the status. null: none.
    time_limit_s: Optional[Float] = Field(60.0, gt=0)
    tol: Float = Field(1e-6, gt=0)
    #: refuse to build an NLP estimated above this many GiB; null: the available memory.
    max_nlp_gb: Optional[Float] = Field(None, gt=0)
    #: initial guess: ``straight`` start->goal line (the paper's), or ``graph``: the spline
    #: fitted to the graph stage's route within graph.budget_fraction * B.
    start: Literal["straight", "graph"] = "straight"
    #: check every k-th IPOPT iterate by the verifier's rules for the anytime record and the
    #: best verified iterate (0: only the final one).
    anytime_every: Int = Field(5, ge=0)


    @model_validator(mode="after")
    def _rules(self):
        _check_spline(self.degree, self.n_control)
        _check_iter("max_iter", self.max_iter)
        _check_tol("tol", self.tol)
        _check_time("time_limit_s", self.time_limit_s)
        return self


class CmaesParams(StrictModel):
    """Baseline: CMA-ES over one B-spline's control points with a penalty."""

    n_control: Int = Field(14, ge=2, le=256)
    degree: Int = Field(3, ge=1, le=5)
    max_iter: Int = Field(1000, ge=1)
    #: null: cma's default 4 + 3 ln(dimension).
    popsize: Optional[Int] = Field(None, ge=2, le=10_000)
    sigma0: Float = Field(0.3, gt=0)
    n_dense: Int = Field(400, ge=2, le=100_000)
    penalty: Float = Field(1000.0, gt=0)
    clearance: Float = Field(0.025, ge=0)
    #: drop obstacles outside the start-goal ellipse E(s, g, B).
    prune: bool = True
    #: wall-clock limit of one run (s); the hit is reported in the status. null: none.
    time_limit_s: Optional[Float] = Field(60.0, gt=0)
    #: initial mean: ``straight`` start->goal line, or ``graph``: the spline fitted to the
    #: graph stage's route within graph.budget_fraction * B.
    start: Literal["straight", "graph"] = "straight"
    #: step size relative to the domain's diagonal (replaces sigma0); null: sigma0 in planning units.
    sigma0_rel: Optional[Float] = Field(None, gt=0, le=1)
    #: IPOP restarts (each from the same initial mean with twice the population, as cma.fmin's
    #: ``restarts`` with ``incpopsize=2``) while evaluations remain.
    restarts: Int = Field(0, ge=0, le=20)
    #: cap on candidate evaluations over all runs; null: max_iter per run alone.
    max_evals: Optional[Int] = Field(None, ge=1)


class DirectIpoptWarmParams(DirectIpoptParams):
    """``direct_ipopt_warm``: direct IPOPT from the graph route (the ablation "graph stage +
    one NLP, no allocation"); iteration-capped, wall time only as a safety net. 28 control
    points: chosen on the tuning split (10, 14, 20, 28 tried; benchmarks/tune_baselines.md)."""

    n_control: Int = Field(28, ge=2, le=256)
    start: Literal["straight", "graph"] = "graph"
    time_limit_s: Optional[Float] = Field(300.0, gt=0)


class CmaesWarmParams(CmaesParams):
    """``cmaes_warm``: CMA-ES from the graph route, step size relative to the domain, IPOP
    restarts, capped by evaluations; wall time only as a safety net."""

    start: Literal["straight", "graph"] = "graph"
    sigma0_rel: Optional[Float] = Field(0.02, gt=0, le=1)
    restarts: Int = Field(2, ge=0, le=20)
    max_evals: Optional[Int] = Field(6000, ge=1)
    time_limit_s: Optional[Float] = Field(300.0, gt=0)


    @model_validator(mode="after")
    def _rules(self):
        _check_spline(self.degree, self.n_control)
        # generations are cheap next to an IPOPT iteration; time_limit_s bounds the run
        check_rule(self.max_iter <= 100 * MAX_SOLVER_ITER, "max_iter", self.max_iter,
                   f"must be <= {100 * MAX_SOLVER_ITER} (iteration counts are bounded)")
        _check_time("time_limit_s", self.time_limit_s)
        return self


class PlannerParams(StrictModel):
    """Everything a planning method reads: the seed and the five planner sections."""

    seed: Int = Field(0, ge=0)
    graph: GraphParams = GraphParams()
    allocation: AllocationParams = AllocationParams()
    refinement: RefinementParams = RefinementParams()
    coupled: CoupledParams = CoupledParams()
    polish: PolishParams = PolishParams()
    sgptools: SgptoolsParams = SgptoolsParams()
    direct_ipopt: DirectIpoptParams = DirectIpoptParams()
    cmaes: CmaesParams = CmaesParams()
    direct_ipopt_warm: DirectIpoptWarmParams = DirectIpoptWarmParams()
    cmaes_warm: CmaesWarmParams = CmaesWarmParams()

    @model_validator(mode="after")
    def _cross_section_rules(self):
        # the polish re-fits each segment with refinement.degree at up to polish.max_control points
        check_rule(self.refinement.degree < self.polish.max_control, "polish.max_control", self.polish.max_control,
                   f"must be > refinement.degree = {self.refinement.degree} (a clamped B-spline of degree p "
                   "needs at least p + 1 control points)")
        return self

    def with_overrides(self, overrides: dict | None) -> "PlannerParams":
        """A validated copy with ``overrides`` (nested mapping) merged over these values."""
        from ..core.config import deep_merge

        if not overrides:
            return self
        base = {k: getattr(self, k).model_dump() if k != "seed" else self.seed for k in PlannerParams.model_fields}
        return PlannerParams.model_validate(deep_merge(base, overrides))

    def planner(self) -> "PlannerParams":
        """The planner sections alone (drops any stage sections of a subclass)."""
        if type(self) is PlannerParams:
            return self
        return PlannerParams.model_validate({k: getattr(self, k) for k in PlannerParams.model_fields})
