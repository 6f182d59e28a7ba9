"""The benchmark sections of the results document, rendered from the benchmark metrics.

:func:`render_benchmark_sections` turns ``metrics/benchmark_synthetic.json`` and
``metrics/benchmark_random.json`` (as written by the two benchmark stages) into
Markdown: per method the verified count, the median J and runtime with their
intervals and the time of each stage; every comparison of two methods with its
paired ratio, win rate, interval and Wilcoxon p; the ablations against the full
method; the anytime analysis; and every target, met or missed, with its numbers.
Where the paper's method or one of our variants loses, the text says so. No
number in the text is typed: each comes from the metrics passed in.
"""
from __future__ import annotations

import math

from .styles import method_label
from .tables import finite

__all__ = ["render_benchmark_sections", "render_benchmark"]


def _f(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "--"
    if isinstance(v, float) and math.isinf(v):
        return "never" if v > 0 else "-inf"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def _pct(v) -> str:
    return "--" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.0f}%"


def _name(m: str) -> str:
    return f"{method_label(m)} (`{m}`)"


def _ci(lo, hi, fmt=_f) -> str:
    return f"[{fmt(lo)}, {fmt(hi)}]"


def _summary_table(summary: list[dict]) -> list[str]:
    stages = [k for k in ("graph", "allocation", "refinement", "redistribution", "coupled", "polish")
              if any(finite(s.get(f"{k}_median_s")) for s in summary)]
    head = ["method", "verified", "median J [95% CI]", "median runtime s [95% CI]"] + [f"{k} s" for k in stages]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in summary:
        cells = [_name(s["method"]), f"{s['verified']}/{s['runs']}",
                 f"{_f(s['J_median'])} {_ci(s['J_ci_low'], s['J_ci_high'])}",
                 f"{_f(s['runtime_median_s'])} {_ci(s['runtime_ci_low_s'], s['runtime_ci_high_s'])}"]
        cells += [_f(s.get(f"{k}_median_s", math.nan)) for k in stages]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _comparison_sentence(c: dict) -> str:
    verdict = ("beats" if c["win_rate"] > 0.5 and c["J_ratio_median"] < 1
               else "loses to" if c["win_rate"] < 0.5 and c["J_ratio_median"] > 1 else "is level with")
    return (f"{_name(c['method'])} {verdict} {_name(c['baseline'])}: lower J on {c['wins']} of {c['n']} "
            f"instances ({_pct(c['win_rate'])}, 95% CI {_ci(c['win_rate_ci_low'], c['win_rate_ci_high'], _pct)}; "
            f"{c['losses']} losses, {c['ties']} ties), median J ratio {_f(c['J_ratio_median'])} "
            f"{_ci(c['J_ratio_ci_low'], c['J_ratio_ci_high'])}, Wilcoxon p = {_f(c['wilcoxon_p'], 2)}.")


def _comparisons(metrics: dict) -> list[str]:
    roles = metrics.get("roles", {})
    comps = metrics.get("comparisons", [])
    best = metrics.get("best_variant_stats") or metrics.get("best_variant")
    out = []
    shown = [c for c in comps if c["method"] in ("hierarchical", best) and c["baseline"] in roles.get("baselines", [])]
    if shown:
        out += ["", "**Paired comparisons** (same instances; an unverified route counts as worst):", ""]
        out += [f"- {_comparison_sentence(c)}" for c in shown]
    losers = [c for c in comps if c["method"] in roles.get("variants", []) and c["win_rate"] < 0.5
              and c["J_ratio_median"] > 1 and c["baseline"] in roles.get("baselines", [])]
    if losers:
        out += ["", "**Where our variants lose:** " + "; ".join(
            f"`{c['method']}` against `{c['baseline']}` (wins {_pct(c['win_rate'])}, median J ratio "
            f"{_f(c['J_ratio_median'])})" for c in losers) + "."]
    abl = [c for c in comps if c["method"] in roles.get("ablations", []) and c["baseline"] == "hierarchical"]
    if abl:
        out += ["", "**Ablations** (each against the full `hierarchical` method; a ratio above 1 means the "
                    "removed stage helps):", ""]
        out += [f"- {_comparison_sentence(c)}" for c in abl]
    return out


def _anytime(metrics: dict) -> list[str]:
    rows = metrics.get("anytime", [])
    if not rows:
        return []
    best = rows[0]["method"]
    out = ["", f"**Anytime** (against {_name(best)}, median runtime {_f(rows[0]['our_runtime_median_s'])} s):", "",
           "| baseline | time to reach its J / its runtime, median [95% CI] | reaches it | worse J at its runtime "
           "[95% CI] | J held then / its J, median [95% CI] |", "|---|---|---|---|---|"]
    for a in rows:
        out.append(f"| {_name(a['baseline'])} | {_f(a['reach_ratio_median'])} "
                   f"{_ci(a['reach_ratio_ci_low'], a['reach_ratio_ci_high'])} | {_pct(a['reached_share'])} | "
                   f"{_pct(a['worse_at_our_runtime'])} {_ci(a['worse_ci_low'], a['worse_ci_high'], _pct)} | "
                   f"{_f(a['J_at_our_runtime_ratio_median'])} "
                   f"{_ci(a['J_at_our_runtime_ratio_ci_low'], a['J_at_our_runtime_ratio_ci_high'])} |")
    return out


def _targets(targets: dict, title: str) -> list[str]:
    if not targets:
        return []
    out = ["", f"**{title}:**", ""]
    for k, v in targets.items():
        ci = f" (95% CI {_ci(v['ci'][0], v['ci'][1])}, n = {v['n']})" if "ci" in v else ""
        shown = "never reached" if v.get("never_reached") else _f(v["measured"])
        out.append(f"- `{k}`: {shown}{ci}, goal {v['goal']}: **{'met' if v['met'] else 'missed'}**")
    return out


def render_benchmark(metrics: dict, title: str) -> str:
    """One benchmark's section (Markdown) from its metrics mapping."""
    lines = [f"## {title}", ""]
    if "split" in metrics:
        lines.append(f"Split `{metrics['split']}`: {metrics.get('n_instances', '--')} instances on "
                     f"{metrics.get('n_layouts', '--')} layouts.")
    else:
        lines.append(f"{metrics.get('n_instances', '--')} instances.")
    st = metrics.get("statistics", {})
    if st:
        lines.append(f"Intervals: percentile bootstrap over instances, {st['n_boot']} resamples, "
                     f"{_pct(st['level'])} coverage, seed {st['seed']}.")
    best = metrics.get("best_variant_stats") or metrics.get("best_variant")
    if best:
        lines.append(f"Best variant (lowest median J): {_name(best)}.")
    lines += [""] + _summary_table(metrics.get("summary_stats", []))
    lines += _comparisons(metrics) + _anytime(metrics)
    for kind, sub in (metrics.get("by_kind_stats") or {}).items():
        comps = [c for c in sub["comparisons"] if c["method"] == sub.get("best_variant")]
        if comps:
            lines += ["", f"*{kind} layouts*, best variant `{sub['best_variant']}`: " + "; ".join(
                f"vs `{c['baseline']}` wins {_pct(c['win_rate'])} {_ci(c['win_rate_ci_low'], c['win_rate_ci_high'], _pct)}"
                f", J ratio {_f(c['J_ratio_median'])}" for c in comps) + "."]
    lines += _targets(metrics.get("reviewer_targets", {}), "Targets against the tuned baselines")
    lines += _targets(metrics.get("targets", {}) if "split" in metrics else {}, "Earlier targets")
    if "split" not in metrics and metrics.get("targets"):
        t = metrics["targets"]
        lines += ["", f"**Targets:** lowest median J among the baselines: "
                      f"**{'met' if t['lowest_median_objective'] else 'missed'}**."]
        for m, v in t.get("speedups", {}).items():
            lines.append(f"- median-runtime speed-up over `{m}`: {_f(v['measured'])}x, goal {_f(v['required'])}x: "
                         f"**{'met' if v['met'] else 'missed'}**")
    return "\n".join(lines) + "\n"


def render_benchmark_sections(synthetic: dict | None, random: dict | None) -> str:
    """The benchmark sections (Markdown) from the two stages' metrics (either may be None)."""
    parts = []
    if synthetic:
        parts.append(render_benchmark(synthetic, "Synthetic cluttered map (`benchmark_synthetic`)"))
    if random:
        parts.append(render_benchmark(random, "Random layouts (`benchmark_random`)"))
    return "\n".join(parts)
