"""The content of the cruise report and of ``docs/results.md``, as blocks built from the stages' metrics.

:func:`report_blocks` gives the cruise report (with figures); :func:`results_blocks`
the results page of the documentation (tables and generated sentences only, no
figures: it lives in the repository while the figures are pipeline outputs).
Every number comes from an input mapping; nothing is typed by hand. Blocks are
those of :mod:`pipeline.reporting.report`.

``inputs`` holds the parsed metrics: ``cases`` (case -> its ``arctic_plan``
metrics), ``gp`` (case -> GP fit), ``obstacles``, ``roadmap``, ``summary``
(``arctic_summary``), ``sweep``, ``ice`` / ``ice_plan``, ``replan``,
``benchmarks`` (name -> metrics), ``benchmark_tables`` (name -> Markdown text),
``resources`` (rows per stage), ``figures`` (name -> PNG path), ``settings``
(setting -> params), ``scaling`` (the ``benchmark_scaling`` metrics) and ``arctic_large``
(the ``arctic_large`` metrics); a missing section is left out.
"""
from __future__ import annotations

import math

from .arctic_tables import (best_variant, error_rows, estimation_rows, fmt_interval, fmt_percent, near_error_share,
                            summary_rows)
from .benchmark_text import render_benchmark
from .report import md_to_blocks
from .styles import method_label
from .tables import finite

__all__ = ["report_blocks", "results_blocks", "target_rows", "resource_rows", "replan_changes", "derived_values",
           "scaling_blocks", "large_arctic_blocks", "LONG_SPLIT"]


def _lat(v) -> str:
    v = float(v)
    return f"{abs(v):g} {'N' if v >= 0 else 'S'}"


def _lon(v) -> str:
    v = float(v)
    return f"{abs(v):g} {'E' if v >= 0 else 'W'}"


def _yes(b) -> str:
    return "met" if b else "missed"


def _verdict(met) -> str:
    """``met`` / ``missed`` / ``not measured`` (``met`` None)."""
    return "not measured" if met is None else _yes(met)


def target_rows(targets: dict) -> list[dict]:
    """Rows ``target, goal, measured, verdict`` from a metrics ``targets`` mapping whose entries
    carry ``goal``/``measured``/``met`` (benchmarks) or the Arctic summary's form; a ``met`` of
    None is "not measured", a yes/no ``measured`` reads yes or no."""
    rows = []
    for name, t in targets.items():
        if not isinstance(t, dict) or "met" not in t:
            continue
        measured = t.get("measured", t.get("best_measured"))
        if t.get("never_reached"):
            measured = "never reached"
        elif isinstance(measured, bool):
            measured = "yes" if measured else "no"
        elif isinstance(measured, list):
            measured = ", ".join("--" if v is None else f"{v:.4g}" for v in measured)
        elif isinstance(measured, float):
            measured = f"{measured:.4g}"
            ci = t.get("ci")
            if isinstance(ci, list) and len(ci) == 2 and all(isinstance(v, float) for v in ci):
                measured += f" [{ci[0]:.4g}, {ci[1]:.4g}], n = {t.get('n', '?')}"
        goal = t.get("goal", t.get("required", ""))
        rows.append({"target": name.replace("_", " "), "goal": goal if not isinstance(goal, float) else f"{goal:g}",
                     "measured": "--" if measured is None else measured, "verdict": _verdict(t["met"])})
    return rows


def resource_rows(resources: list[dict]) -> tuple[list[dict], float]:
    """Per-stage wall time, CPU time, peak RSS and load (last run of each), and the total wall time."""
    rows = [{"stage": r.get("stage", "?"), "wall time (s)": f"{r.get('wall_s', math.nan):.1f}",
             "CPU time (s)": f"{r.get('cpu_s', math.nan):.1f}",
             "peak RSS (MiB)": f"{r.get('peak_rss_mb', math.nan):.0f}",
             "load average": f"{r.get('load_average_1min', math.nan):.2f}"} for r in resources]
    total = float(sum(r.get("wall_s", 0.0) for r in resources))
    return rows, total


def replan_changes(rp: dict) -> dict:
    """Relative changes of the replanned cruise against the non-adaptive plan (fractions, nan when the
    reference is missing or zero): ``J_change`` of J given the stations, ``wrmse_change`` of the final
    weighted RMSE."""
    def rel(a, b):
        return (rp[a] - rp[b]) / rp[b] if rp.get(b) else math.nan

    return {"J_change": rel("J_stations_replanned", "J_nonadaptive"),
            "wrmse_change": rel("final_wrmse_replanned", "final_wrmse_nonadaptive")}


def derived_values(inputs: dict) -> dict:
    """The numbers the report and ``docs/results.md`` print that no other stage's metrics hold, computed
    here from them: the replanned cruise's relative changes (:func:`replan_changes`), the total wall
    time of the stages (:func:`resource_rows`) and, per case, setting, budget and method, the share of
    the weighted squared error near the stations
    (:func:`~pipeline.reporting.arctic_tables.near_error_share`). The report stage writes them to its
    metrics, so every printed number can be traced to a metrics file."""
    near = {c: {st: {b: {m: near_error_share(r["error_split"]) for m, r in plans.items() if "error_split" in r}
                     for b, plans in sres["plans"].items()}
                for st, sres in res["settings"].items()}
            for c, res in inputs["cases"].items()}
    out = {"total_wall_s": resource_rows(inputs.get("resources", []))[1], "near_error_share": near}
    if inputs.get("replan"):
        out["replan"] = replan_changes(inputs["replan"])
    return out


def _headroom_sentence(bg: dict) -> str:
    """Why the best change is what it is (a missed target's reason), from ``best_row``'s numbers:
    the GP's expected weighted RMSE, which the planner lowers, and stations placed with no route."""
    r = bg.get("best_row") or {}
    ex, gr = r.get("expected_vs_graph"), r.get("greedy_vs_graph")
    if bg.get("met") or ex is None:
        return ""
    out = (f" Why: on that route ({r['setting']}, {r.get('budget_km', math.nan):.0f} km) the GP's own expected "
           f"weighted RMSE, the quantity the planner lowers, changes by {fmt_percent(ex)} against graph-only"
           + (", so even a realised error that matched the model exactly would miss the goal"
              if ex > bg.get("goal", -math.inf) else ""))
    if gr is not None:
        out += (f"; as many stations placed anywhere with no route joining them would give {fmt_percent(gr)}: most "
                f"of the gap lies in tying the stations to one connected path along the roadmap's corridors within "
                f"the budget (and in how well the planner lays that path), not in the measurement noise")
    return out + "."


def _prior_sentence(bp: dict) -> str:
    """A missed below-prior target's reason: how far below the prior stations with no route would be."""
    r = bp.get("best_row") or {}
    g = r.get("greedy_vs_prior")
    if bp.get("met") or g is None:
        return ""
    return (f" As many stations placed anywhere with no route joining them would be {100 * -g:.1f}% below: "
            f"tying the stations to one route, not the field, holds the map back.")


def _high_low_detail(hl: dict) -> str:
    """The high-against-low-budget target's numbers per setting (the best variant's paired change with
    its interval), and why where the high budget's map is worse although the planner's J fell."""
    parts, why = [], []
    for r in hl.get("settings", []):
        if r.get("relative") is None:
            continue
        ci = r.get("ci") or [None, None]
        parts.append(f"{r['setting']}: {fmt_percent(r['relative'], ci[0], ci[1])}")
        j_hi, j_lo = r.get("objective_high"), r.get("objective_low")
        if not r.get("below") and r["relative"] > 0 and j_hi is not None and j_lo is not None and j_hi < j_lo:
            why.append(f"in the {r['setting']} setting the planner's own J fell from {j_lo:.4g} to {j_hi:.4g} while "
                       f"the map's weighted RMSE rose: that objective is not the map's error")
    if not parts:
        return "no setting has a best variant at both budgets"
    return "paired change of the best variant, " + "; ".join(parts) + ("; " + "; ".join(why) if why else "")


def _arctic_targets(summary: dict) -> list[str]:
    """Sentences for the Arctic targets, with the numbers, met or missed."""
    t = summary.get("targets", {})
    case = t.get("target_case", "?")
    out = []
    bg = t.get("below_graph_by_goal")
    if bg:
        best = bg.get("best_measured")
        out.append(f"{case}: best hierarchical variant at least {100 * -bg['goal']:.0f}% below graph-only with the "
                   f"interval excluding zero: {_yes(bg['met'])} (best paired change "
                   f"{fmt_percent(best) if best is not None else '--'})." + _headroom_sentence(bg))
    hl = t.get("high_below_low")
    if hl:
        out.append(f"{case}: high budget below the low budget, interval excluding zero: {_yes(hl['met'])} "
                   f"({_high_low_detail(hl)}).")
    bp = t.get("below_prior_at_high")
    if bp:
        best = bp.get("best_measured")
        out.append(f"{case}: at the high budget at least {100 * bp['goal']:.0f}% below the prior-only map: "
                   f"{_yes(bp['met'])} (best {100 * best:.1f}% below)." + _prior_sentence(bp) if best is not None else
                   f"{case}: at the high budget below the prior-only map: no verified route.")
    for c, v in t.get("every_case_below_graph", {}).items():
        out.append(f"{c}: best variant below graph-only at the high budget (interval excluding zero): "
                   f"{_yes(v['met'])}.")
    return out


def _case_sentences(res: dict) -> list[str]:
    """What the case's numbers say: the best variant per setting at the high budget against graph-only,
    the budget change and the error no route of the budget can see."""
    out = []
    km = res["budget_unit_km"]
    high, low = res["high_budget"], res["low_budget"]
    for st, sres in res["settings"].items():
        plans = sres["plans"].get(high, {})
        best = best_variant(plans)
        g = plans.get("graph")
        if not best or not g or "cruises" not in g:
            out.append(f"{st}: no verified hierarchical and graph-only route at {float(high) * km:.0f} km.")
            continue
        r = plans[best]
        vs, bound = r["vs_graph"], sres["bound"][high]
        hl = sres.get("high_vs_low", {}).get(best)
        es = r.get("error_split", {})
        out.append(
            f"{st} ({sres.get('label', '')}), {float(high) * km:.0f} km: the best variant, "
            f"{method_label(best)}, has a weighted RMSE of {r['cruises']['weighted_rmse']:.4f} against "
            f"graph-only's {g['cruises']['weighted_rmse']:.4f} "
            f"({fmt_percent(vs['relative'], vs['relative_ci_low'], vs['relative_ci_high'])}, "
            f"{vs['n_cruises']} paired cruises, Wilcoxon p = {vs['wilcoxon_p']:.2g}) and the prior-only map's "
            f"{r['cruises']['prior_weighted_rmse']:.4f}"
            + (f"; against its own {float(low) * km:.0f} km route "
               f"{fmt_percent(hl['relative'], hl['relative_ci_low'], hl['relative_ci_high'])}" if hl else "")
            + f". {100 * es.get('far_error_share', math.nan):.0f}% of its map's weighted squared error lies farther "
              f"than two length scales from every station; no route of {float(high) * km:.0f} km can bring more "
              f"than {100 * bound['max_weight_share_seen']:.0f}% of the importance weight within that distance"
            + (f", and at least {100 * bound['untouchable_share']:.0f}% of the prior map's weighted squared error "
               f"stays out of its reach." if bound["untouchable_share"] >= 0.005 else
               ", but that bound rules out less than 0.5% of the prior map's weighted squared error: the error "
               "beyond two length scales is where this route did not go, not where no route could.")
            + (f" For reference, {bound['greedy_stations']['n_stations']} stations placed anywhere with no route "
               f"joining them (greedily for the GP's expected error) give a weighted RMSE of "
               f"{bound['greedy_stations']['weighted_rmse']:.4f}." if "greedy_stations" in bound else ""))
    return out


#: A hierarchical route shorter than this share of its budget gets a sentence on its budget use.
SHORT_OF_BUDGET = 0.95


def _budget_use_sentences(res: dict) -> list[str]:
    """Why a hierarchical route at the high budget stops short of it: its length, how many of its
    segments are curved and how many the allocation gave no slack (``segments`` of the metrics)."""
    out = []
    km, high = res["budget_unit_km"], res["high_budget"]
    for st, sres in res["settings"].items():
        for m, r in sres["plans"].get(high, {}).items():
            seg = r.get("segments")
            if not (m.startswith("hierarchical") and seg and r.get("feasible") and finite(r.get("length_km"))):
                continue
            share = r["length_km"] / r["budget_km"]
            if share >= SHORT_OF_BUDGET:
                continue
            text = (f"{st}, {r['budget_km']:.0f} km: {method_label(m)} sails {r['length_km']:.0f} km "
                    f"({100 * share:.0f}% of the budget); {seg['curved']} of its {seg['n']} segments "
                    f"{'is' if seg['curved'] == 1 else 'are'} curved")
            if seg["no_slack"]:
                text += (f", and the allocation gave {seg['no_slack']} of them no budget beyond their edge (its "
                         f"coverage objective counts a test point once some segment's ellipse reaches it, so "
                         f"once every point is within reach, more length buys it nothing)")
            elif finite(seg.get("allocated")):
                text += f"; the allocation handed out {seg['allocated'] * km:.0f} km, and the curves end shorter"
            planned = seg.get("planned_budget")
            if finite(planned) and planned < r["budget_km"] / km * (1 - 1e-9):
                text += (f"; the budget ladder kept the route planned for {planned * km:.0f} km, whose J is "
                         f"lower than that of the one planned for the whole budget")
            if m == "hierarchical" and seg.get("redistribution_rounds"):
                receivers = ("every segment, the straight ones too (underway sampling: more length is more "
                             "measurements)" if seg.get("redistribution_to_straight") else "the curved segments")
                text += (f"; the redistribution, which hands what is left to {receivers}, kept "
                         f"{seg['redistribution_kept']} of its {seg['redistribution_rounds']} rounds")
                if st == "paper":
                    text += (" (a round is kept only when J drops: with a fixed count of measurements a longer "
                             "route spreads them thinner)")
            out.append(text + ".")
    return out


def _arctic_blocks(inputs: dict, with_figures: bool) -> list:
    blocks: list = []
    summary = inputs.get("summary")
    cases = inputs["cases"]
    figs = inputs.get("figures", {})
    blocks.append(("h2", "What the plan buys for the map"))
    first = next(iter(cases.values()))
    n = first["n_cruises"]
    blocks.append(("p", f"Every route is sailed {n} times in simulation (one noise seed each, the same seeds for "
                        f"every route): the truth field sampled at the stations plus Gaussian noise of the fitted "
                        f"noise variance, then the GP map over every water cell. Tables give the mean "
                        f"importance-weighted RMSE with its 95% bootstrap interval over the cruises, and every "
                        f"method's paired change against graph-only on the same seeds. The intervals cover the "
                        f"measurement noise only: each case is one real field."))
    if summary:
        blocks.append(("table", summary["rows"], "All cases at the high budget (best hierarchical variant per "
                                                 "case and setting)."))
        if with_figures and figs.get("summary"):
            blocks.append(("figure", figs["summary"], "Weighted RMSE per case and setting: prior-only map (dotted), "
                                                      "graph-only and the best hierarchical variant at the low "
                                                      "(open) and high (filled) budget, with 95% intervals."))
        blocks.append(("h3", "Targets"))
        blocks.append(("ul", _arctic_targets(summary)))
    for case, res in cases.items():
        blocks.append(("h3", f"Case {case}: {res['label']} ({res['kind']})"))
        gp = inputs.get("gp", {}).get(case, {})
        k = res["kernel"]
        km = res["budget_unit_km"]
        blocks.append(("p", f"Field {res.get('field_source')} of {res.get('field_date')}; GP fit by marginal "
                            f"likelihood: length scale {k['lengthscale'] * km:.0f} km, signal variance "
                            f"{k['variance']:.3g}, noise variance {k['noise_variance']:.2g}, constant prior mean "
                            f"{res['prior_mean']:.3f} (the mean of the {gp.get('n_points', '?')} ocean cells of the "
                            f"fit); {res['n_water_cells']} water cells; prior-only weighted RMSE "
                            f"{res['prior_weighted_rmse']:.4f}."))
        blocks.append(("ul", _case_sentences(res) + _budget_use_sentences(res)))
        blocks.append(("table", estimation_rows(res), f"Estimation, {res['label']}."))
        blocks.append(("table", error_rows(res), f"Where the error is, {res['label']}."))
        if with_figures:
            for key, png in figs.get(f"case:{case}", {}).items():
                blocks.append(("figure", png, _figure_caption(key, res)))
    return blocks


def _figure_caption(key: str, res: dict) -> str:
    if key == "truth":
        return f"Truth field: {res['label']} sea-ice concentration on the planning grid."
    if key.startswith("error_maps_"):
        return (f"Importance-weighted squared error of the first cruise's map, setting {key[len('error_maps_'):]}: "
                f"graph-only and the best variant at both budgets, one colour scale.")
    if key.startswith("plan_"):
        return f"{key[len('plan_'):]}: route, stations and GP posterior mean of the first cruise."
    if key == "baselines":
        return "Whole-route baselines; infeasible routes dashed, with the verifier's reason."
    return key


#: The name of the long test split's benchmark section (``inputs["benchmarks"]`` key).
LONG_SPLIT = "random layouts, long test split"


def _seed_runs(seeds) -> str:
    """Sorted integers as runs: ``[1, 2, 3, 7]`` -> ``"1-3, 7"``."""
    runs: list[list[int]] = []
    for x in sorted(int(v) for v in seeds):
        if runs and x == runs[-1][1] + 1:
            runs[-1][1] = x
        else:
            runs.append([x, x])
    return ", ".join(f"{a}-{b}" if b > a else f"{a}" for a, b in runs)


def _long_split_note(m: dict) -> str:
    """How the long test split was run, from its metrics."""
    wall = m.get("wall_time_s")
    seeds = m.get("layout_seeds")
    where = f"layout seeds {_seed_runs(seeds)}" if seeds else "the test seed range"
    return (f"The long test split: {m.get('n_instances', '--')} instances on {m.get('n_layouts', '--')} layouts "
            f"({where}), every method, run once by hand (`python -m pipeline stage benchmark_random "
            f"--params benchmarks/long_test_split.yaml`; {_num(wall, '.0f')} s of wall time when it ran), not by "
            f"`dvc repro`. These are the benchmark's published numbers; the section above is the default run's "
            f"short test split.")


def _benchmark_blocks(inputs: dict) -> list:
    blocks: list = []
    for name, m in inputs.get("benchmarks", {}).items():
        blocks.append(("h2", f"Benchmark: {name}"))
        if name == LONG_SPLIT:
            blocks.append(("p", _long_split_note(m)))
        # per method J and runtime with intervals and stage times, every paired comparison (win
        # rate, ratio, interval, Wilcoxon p), where our variants lose, ablations, anytime, targets
        body = render_benchmark(m, name).split("\n", 1)[1]
        blocks += md_to_blocks(body)
        md = inputs.get("benchmark_tables", {}).get(name)
        if md:
            blocks.append(("p", "The stage's summary table (means, spreads, time without solver builds"
                                + (", the paper's medians beside ours" if "paper" in md else "") + "):"))
            blocks.append(("raw_md", md))
    return blocks


def _num(v, spec: str) -> str:
    """``v`` formatted with ``spec``, or ``"--"`` for NaN, infinities and None."""
    return format(float(v), spec) if finite(v) else "--"


#: The heading and the first paragraph of the full-sizes scaling run (made by hand, not by dvc repro).
FULL_SCALING_TITLE = "Scaling, full sizes"
FULL_SCALING_NOTE = ("The full sizes (`benchmark_scaling.preset: full`, up to 200 roadmap vertices, 5,000 obstacles, "
                     "2,000 test points and 1,000 measurements), run once by hand, not by `dvc repro`, which it "
                     "would make too long (its own wall time is below): `python -m pipeline stage benchmark_scaling "
                     "--params benchmarks/scaling_full.yaml`. The large-map targets are measured here.")


def scaling_blocks(m: dict | None, figures: dict | None = None, title: str = "Scaling",
                   note: str | None = None) -> list:
    """The "Scaling" section from the ``benchmark_scaling`` metrics.

    Parameters
    ----------
    m : dict or None
        The stage's metrics: ``preset``, ``sizes`` (axis -> list of sizes), ``seeds`` (list),
        ``n_plans``, ``fits`` (axis -> quantity -> ``{"exponent", "ci95", "n", "n_sizes"}``),
        ``targets`` (list of ``{"target", "value", "met"}``, ``met`` None when not measured),
        ``plans_cpu_s`` and ``wall_time_s`` (s). None or empty: no section.
    figures : dict, optional
        ``"scaling_cpu"`` / ``"scaling_rss"`` -> PNG path of the stage's log-log plots; only the
        present ones are shown (none on the results page).
    title : str, optional
        The section's heading.
    note : str, optional
        A paragraph placed first (how the run was made, when it is not ``dvc repro``'s).

    Returns
    -------
    list
        Report blocks (see :mod:`pipeline.reporting.report`): a heading, a paragraph, the table
        of the fitted exponents of the wall and CPU times (one row per axis and quantity), the
        figures given and the table of the targets.
    """
    if not m:
        return []
    figures = figures or {}
    sizes = "; ".join(f"{a.replace('_', ' ')} {', '.join(str(n) for n in ns)}"
                      for a, ns in m.get("sizes", {}).items())
    seeds = m.get("seeds", [])
    blocks: list = [("h2", title)] + ([("p", note)] if note else [])
    blocks.append(("p", f"The hierarchical planner (and the polish) on synthetic instances with one size varied at "
                        f"a time: preset `{m.get('preset', '?')}`, sizes {sizes or '--'}; "
                        f"{'seed' if len(seeds) == 1 else 'seeds'} {', '.join(str(s) for s in seeds) or '--'}; "
                        f"{m.get('n_plans', '--')} plans, {_num(m.get('plans_cpu_s'), '.0f')} CPU s in the plans "
                        f"and {_num(m.get('wall_time_s'), '.0f')} s of wall time for the stage. The times are those "
                        f"of the machine recorded under Time and memory, with the load it had; another machine of "
                        f"this kind may be about 3x slower. Each exponent is a least-squares slope on log-log axes "
                        f"over the few sizes of its axis"
                        + (" and one seed" if len(seeds) == 1 else "")
                        + ", so its 95% interval is wide: read the exponents as rough, not as measured laws."))
    rows = []
    for axis, qs in m.get("fits", {}).items():
        for q, f in qs.items():
            if not q.endswith(("_wall_s", "_cpu_s")):
                continue
            ci = f.get("ci95")
            ok = isinstance(ci, (list, tuple)) and len(ci) == 2 and all(finite(v) for v in ci)
            stage, _, kind = q.rpartition("_")[0].rpartition("_")
            rows.append({"axis": axis.replace("_", " "),
                         "quantity": f"{stage} {'wall' if kind == 'wall' else 'CPU'} time",
                         "exponent": _num(f.get("exponent"), ".2f"),
                         "95% interval": f"[{ci[0]:.2f}, {ci[1]:.2f}]" if ok else "--",
                         "n points": str(f.get("n", "--")), "sizes": str(f.get("n_sizes", "--"))})
    if rows:
        blocks.append(("table", rows, "Fitted exponents k of time ~ size^k per axis (each size varied alone; "
                                      "hierarchical = graph + allocation + refinement, plan = all with the "
                                      "polish), with the 95% interval of the slope (-- where too few points)."))
    for key, cap in (("scaling_cpu", "CPU time of each stage against each size (log-log), fitted exponents k "
                                     "in the legend."),
                     ("scaling_rss", "Peak resident memory against each size (log-log).")):
        if figures.get(key):
            blocks.append(("figure", figures[key], cap))
    trows = [{"target": t.get("target", "?"), "value": "--" if t.get("value") is None else str(t["value"]),
              "verdict": _verdict(t.get("met"))} for t in m.get("targets", [])]
    if trows:
        blocks.append(("table", trows, "Targets of benchmark_scaling, as the stage measured them (not measured: "
                                       "the value says why)."))
    return blocks


def _is_graph_route(r: dict) -> bool:
    return "fallback" in str(r.get("status", "")) or (finite(r.get("vs_graph")) and float(r["vs_graph"]) == 0.0)


def large_arctic_blocks(m: dict | None) -> list:
    """The "The large Arctic case" section from the ``arctic_large`` metrics.

    Parameters
    ----------
    m : dict or None
        The stage's metrics: disabled, ``{"enabled": False, "message": str}``; enabled, the
        problem size (``n_pieces``, ``n_vertices``, ``n_edges``, ``n_test_points``,
        ``n_measurements_at_budget``, ``budget_km`` in km), ``methods`` (method -> its record:
        ``objective``, ``objective_graph``, ``vs_graph`` as a fraction, ``refined``, ``status``,
        ``verified``, ``plan_wall_s`` and ``plan_cpu_s`` in s, ``peak_rss_mb`` in MiB) and
        ``targets`` (name -> ``{"goal", "measured", "met"}``). None or empty: no section.

    Returns
    -------
    list
        Report blocks (see :mod:`pipeline.reporting.report`): a heading and either the
        message or a paragraph, the table of the methods and the table of the targets.
    """
    if not m:
        return []
    blocks: list = [("h2", "The large Arctic case")]
    if not m.get("enabled"):
        blocks.append(("p", f"Not run: {m.get('message', 'the stage is disabled')}."))
        return blocks
    methods = m.get("methods", {})
    blocks.append(("p", f"Baffin Bay to the Beaufort Sea on the Natural Earth 10m coastline: "
                        f"{m.get('n_pieces', '--')} convex land pieces, a roadmap of {m.get('n_vertices', '--')} "
                        f"vertices and {m.get('n_edges', '--')} edges, {m.get('n_test_points', '--')} test points, "
                        f"{m.get('n_measurements_at_budget', '--')} measurements at the full budget of "
                        f"{_num(m.get('budget_km'), '.0f')} km (underway sampling); J of the graph-only route "
                        f"{_num(m.get('objective_graph'), '.4f')}. Each method is planned alone and timed on the "
                        f"machine recorded under Time and memory; routes are verified against the true 10m land."))
    rows, notes = [], []
    for name, r in methods.items():
        rows.append({"method": method_label(name), "J": _num(r.get("objective"), ".4f"),
                     "J vs graph-only": fmt_percent(r["vs_graph"]) if finite(r.get("vs_graph")) else "--",
                     "segments refined": str(r.get("refined", "--")), "status": str(r.get("status", "--")),
                     "verified": "yes" if r.get("verified") else "no",
                     "plan wall (s)": _num(r.get("plan_wall_s"), ".1f"), "CPU (s)": _num(r.get("plan_cpu_s"), ".1f"),
                     "peak (MiB)": _num(r.get("peak_rss_mb"), ".0f")})
        if _is_graph_route(r):
            notes.append(f"{method_label(name)} returned the graph-only route (status {r.get('status', '--')}, "
                         f"{r.get('refined', '--')} segments refined): on this case it gains nothing over "
                         f"graph-only.")
        elif finite(r.get("vs_graph")):
            notes.append(f"{method_label(name)}: J {fmt_percent(r['vs_graph'])} against graph-only "
                         f"({r.get('refined', '--')} segments refined, status {r.get('status', '--')}).")
    if rows:
        blocks.append(("table", rows, "The large Arctic case per method: J (lower is better), its relative change "
                                      "against the graph-only route, plan wall and CPU time and peak memory."))
    if notes:
        blocks.append(("ul", notes))
    trows = target_rows(m.get("targets", {}))
    if trows:
        blocks.append(("table", trows, "Targets of the large Arctic case."))
    return blocks


def _ice_replan_blocks(inputs: dict, with_figures: bool) -> list:
    blocks: list = []
    ice, ip = inputs.get("ice"), inputs.get("ice_plan")
    figs = inputs.get("figures", {})
    if ip:
        blocks.append(("h2", "Ice the ship cannot enter"))
        blocks.append(("p", f"Case {ip.get('case')}, setting {ip.get('setting')}: no-go ice = cells above the "
                            f"vessel's concentration limit {ip.get('limit')} (and cells of unknown concentration), "
                            f"buffered by {ice.get('buffer_km', '?') if ice else '?'} km and split into convex pieces "
                            f"like the land; every route is also checked against the raster itself. Weighted RMSE "
                            f"is the mean over {ip.get('n_cruises')} simulated cruises."))
        rows = [{"budget (km)": f"{r['budget_km']:.0f}", "obstacles": r["variant"], "J": r["objective"],
                 "weighted RMSE": r.get("wrmse", math.nan),
                 "length (km)": f"{r['length_km']:.0f}" if finite(r.get("length_km")) else "--",
                 "runtime (s)": f"{r['runtime_s']:.1f}" if finite(r.get("runtime_s")) else "--",
                 "verified": "yes" if r["verified"] else "no",
                 "enters no-go ice": "yes" if r.get("enters_nogo_ice") else "no"} for r in ip.get("rows", [])]
        if rows:
            blocks.append(("table", rows, "Hierarchical with and without the ice limit."))
        if with_figures:
            for key, cap in (("ice_map", "No-go ice (buffered convex pieces) and the land."),
                             ("ice_vs_land_map", "Routes with (solid) and without (dashed) the ice limit.")):
                if figs.get(key):
                    blocks.append(("figure", figs[key], cap))
    rp = inputs.get("replan")
    if rp:
        blocks.append(("h2", "Replanning at sea"))
        ch = replan_changes(rp)
        rel_j, rel_w = ch["J_change"], ch["wrmse_change"]
        blocks.append(("p", f"The cruise simulated leg by leg ({rp.get('stations_per_leg')} stations per leg), the "
                            f"rest replanned from the ship's position with the budget left after each leg: executed "
                            f"track {rp.get('executed_length_km', math.nan):.0f} km of "
                            f"{rp.get('budget_km', math.nan):.0f} km, verified "
                            f"{'yes' if rp.get('executed_verified') else 'no'}; J "
                            f"{rp.get('J_stations_replanned', math.nan):.4f} replanned against "
                            f"{rp.get('J_nonadaptive', math.nan):.4f} non-adaptive ({fmt_percent(rel_j)}); final "
                            f"weighted RMSE {rp.get('final_wrmse_replanned', math.nan):.4f} against "
                            f"{rp.get('final_wrmse_nonadaptive', math.nan):.4f} ({fmt_percent(rel_w)}), one noise "
                            f"seed."))
        if with_figures and figs.get("replan_rmse"):
            blocks.append(("figure", figs["replan_rmse"], "Weighted RMSE after each leg, replanned and non-adaptive."))
    sw = inputs.get("sweep")
    if sw:
        blocks.append(("h2", "Budget sweep"))
        rows = [{"budget (km)": f"{r['budget_km']:.0f}", "method": method_label(r["method"]),
                 "weighted RMSE": r.get("weighted_rmse", math.nan), "J": r["objective"],
                 "verified": "yes" if r["feasible"] else "no"}
                for b in sorted(sw["budgets"], key=float) for r in sw["budgets"][b].values()]
        blocks.append(("table", rows, f"Case {sw.get('case')}, setting {sw.get('setting')}: weighted RMSE (mean over "
                                      f"{sw.get('n_cruises')} cruises) and J against the budget."))
        if with_figures and figs.get("sweep"):
            blocks.append(("figure", figs["sweep"], "Weighted RMSE and J against the budget."))
    return blocks


def _scale_blocks(inputs: dict, with_figures: bool) -> list:
    """Scaling (the default run's, then the full sizes') and the large Arctic case."""
    return (scaling_blocks(inputs.get("scaling"), inputs.get("figures", {}) if with_figures else None)
            + scaling_blocks(inputs.get("scaling_full"), title=FULL_SCALING_TITLE, note=FULL_SCALING_NOTE)
            + large_arctic_blocks(inputs.get("arctic_large")))


def _setup_blocks(inputs: dict) -> list:
    obs, rm = inputs.get("obstacles", {}), inputs.get("roadmap", {})
    first = next(iter(inputs["cases"].values()))
    km = first["budget_unit_km"]
    region = inputs.get("region", {})
    items = []
    if region:
        items.append(f"Region {_lat(region['lat_min'])} to {_lat(region['lat_max'])}, {_lon(region['lon_min'])} to "
                     f"{_lon(region['lon_max'])}; 1 planning unit = {km:g} km.")
    items.append("Budgets: " + ", ".join(f"{float(b) * km:.0f} km" for b in first["budgets"]) + ".")
    for st, sp in inputs.get("settings", {}).items():
        items.append(f"Setting {st}: {sp.get('label', '')}.")
    items.append(f"Land: {obs.get('piece_count', '?')} convex pieces (paper: {obs.get('paper_piece_count', 90)}) "
                 f"from Natural Earth {obs.get('resolution', '?')}; routes are also verified against the "
                 f"unsimplified land. Roadmap: {rm.get('n_vertices', '?')} vertices, {rm.get('n_edges', '?')} edges.")
    items.append(f"Cases: " + "; ".join(f"{c} = {r['label']} ({r['kind']})" for c, r in inputs["cases"].items()) + ".")
    return [("h2", "Set-up"), ("ul", items)]


def report_blocks(inputs: dict) -> list:
    """The cruise report: set-up, what the plan buys for the map (all cases), ice, replanning, the
    sweep, the benchmarks, scaling, the large Arctic case, the cruise-plan files, time and memory,
    how to reproduce."""
    blocks = [("h1", "Arctic cruise report: informative sea-ice sampling in the Canadian Arctic Archipelago"),
              ("p", "Generated by the `report` stage from the pipeline's metrics and figure files; reproduce it "
                    "with `dvc repro`.")]
    blocks += _setup_blocks(inputs)
    blocks += _arctic_blocks(inputs, with_figures=True)
    blocks += _ice_replan_blocks(inputs, with_figures=True)
    blocks += _benchmark_blocks(inputs)
    blocks += _scale_blocks(inputs, with_figures=True)
    files = inputs.get("cruise_files", [])
    blocks.append(("h2", "Cruise-plan files"))
    blocks.append(("table", files, "Files for the bridge, the cruise office and the GIS (every verified route).")
                  if files else ("p", "(no verified route)"))
    rows, total = resource_rows(inputs.get("resources", []))
    if rows:
        blocks.append(("h2", "Time and memory"))
        blocks.append(("table", rows, f"Wall time, CPU time and peak resident memory per stage (last run of each, "
                                      f"{inputs.get('machine', 'this machine')}); total {total:.0f} s of wall time."))
    blocks.append(("h2", "Reproduce"))
    blocks.append(("code", "python -m pip install -e . && dvc repro"))
    return blocks


def results_blocks(inputs: dict) -> list:
    """``docs/results.md``: the results of the last ``dvc repro``, tables and sentences only."""
    blocks = [("h1", "Results"),
              ("p", "Written by the `report` stage of `dvc repro` from the metrics in `metrics/`; do not edit by "
                    "hand. Figures: `reports/report.html`.")]
    blocks += _setup_blocks(inputs)
    blocks += _arctic_blocks(inputs, with_figures=False)
    blocks += _ice_replan_blocks(inputs, with_figures=False)
    blocks += _benchmark_blocks(inputs)
    blocks += _scale_blocks(inputs, with_figures=False)
    rows, total = resource_rows(inputs.get("resources", []))
    if rows:
        blocks.append(("h2", "Time and memory"))
        blocks.append(("table", rows, f"Per stage, last run of each ({inputs.get('machine', 'this machine')}); "
                                      f"total {total:.0f} s of wall time."))
    return blocks
