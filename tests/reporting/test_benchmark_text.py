"""The benchmark text says who loses, with the numbers from the metrics."""
import math

from pipeline.reporting.benchmark_text import render_benchmark_sections


def _comp(method, baseline, win, ratio, n=30):
    wins = round(win * n)
    return {"method": method, "baseline": baseline, "n": n, "J_ratio_median": ratio, "J_ratio_ci_low": ratio * 0.9,
            "J_ratio_ci_high": ratio * 1.1, "win_rate": win, "win_rate_ci_low": max(0, win - 0.15),
            "win_rate_ci_high": min(1, win + 0.15), "wins": wins, "losses": n - wins, "ties": 0, "wilcoxon_p": 0.0123}


def _metrics():
    summ = [{"method": m, "runs": 30, "verified": 30, "J_median": j, "J_ci_low": j - 1, "J_ci_high": j + 1,
             "runtime_median_s": t, "runtime_ci_low_s": t / 2, "runtime_ci_high_s": t * 2,
             "graph_median_s": 0.01, "refinement_median_s": math.nan}
            for m, j, t in (("hierarchical", 92.6, 0.4), ("hierarchical_polish", 44.4, 1.0), ("cmaes_warm", 60.1, 9.0),
                            ("hierarchical_no_allocation", 99.0, 0.3))]
    return {"split": "validation", "n_instances": 30, "n_layouts": 6,
            "statistics": {"n_boot": 2000, "level": 0.95, "seed": 0},
            "roles": {"variants": ["hierarchical", "hierarchical_polish"], "ablations": ["hierarchical_no_allocation"],
                      "baselines": ["cmaes_warm"]},
            "best_variant_stats": "hierarchical_polish", "summary_stats": summ,
            "comparisons": [_comp("hierarchical", "cmaes_warm", 10 / 30, 1.31),
                            _comp("hierarchical_polish", "cmaes_warm", 27 / 30, 0.74),
                            _comp("hierarchical_no_allocation", "hierarchical", 0.2, 1.07)],
            "anytime": [], "reviewer_targets": {"best_win_rate_vs_cmaes_warm": {
                "measured": 0.9, "goal": ">= 0.8", "met": True, "ci": [0.74, 0.97], "n": 30}}}


def test_losses_are_said_with_numbers():
    md = render_benchmark_sections(None, _metrics())
    assert "`hierarchical` against `cmaes_warm` (wins 33%, median J ratio 1.31)" in md
    assert "loses to CMA-ES, warm start, tuned (`cmaes_warm`): lower J on 10 of 30 instances" in md
    assert "beats CMA-ES, warm start, tuned (`cmaes_warm`): lower J on 27 of 30" in md
    assert "Ablations" in md and "lower J on 6 of 30" in md
    assert "| Hierarchical + joint polish (ours) (`hierarchical_polish`) | 30/30 | 44.4 [43.4, 45.4] |" in md
    assert "`best_win_rate_vs_cmaes_warm`: 0.9 (95% CI [0.74, 0.97], n = 30), goal >= 0.8: **met**" in md
    assert "refinement s" not in md        # a stage no method reports is left out
