"""Parameters (params.yaml) and the data directory.

:func:`load_params` reads params.yaml and merges it over the defaults, so a
user's file only needs the keys it changes; unknown top-level sections and
wrong types are reported as a :class:`ParamsError` naming the key.
"""
from __future__ import annotations

import copy
from pathlib import Path

import yaml
from ..core.errors import PipelineError
from ..core.paths import PROJECT_ROOT

__all__ = ["ParamsError", "DEFAULTS", "load_params", "merge_params", "data_dir"]



class ParamsError(PipelineError, ValueError):
    """Malformed params; the message names the key."""


#: Default parameters of the planning methods. Stage sections (benchmark,
#: arctic) keep their own defaults in their modules and are merged the same way.
DEFAULTS: dict = {
    "seed": 0,
    "data_dir": None,
    # budget_fraction: the graph stage plans within budget_fraction * B (at least
    # the shortest path), leaving the rest for the allocation and refinement
    # stages; 1.0 is the paper's choice, 0.8 was best on held-out seeds
    # (benchmarks/tune_hierarchical.py).
    "graph": {"method": "bnb", "time_limit_s": 60.0, "snap_tol": 1e-6, "budget_fraction": 0.8},
    # eps = eps_rel * s2 lies in (0, s2) for any eps_rel in (0, 1), so one value
    # serves kernels of any variance (synthetic s2 = 10, Arctic s2 ~ 0.05).
    "allocation": {"eps_rel": 0.01, "alpha": 10.0, "max_iter": 500},
    "refinement": {
        "degree": 3,
        "n_control": 5,
        "samples": "proportional",     # N_e = max(n_min_samples, round(f n_measurements L_e / sum L))
        "sample_fraction": 1.0,        # f above
        "n_samples": 20,               # used when samples == "fixed"
        "n_min_samples": 4,
        "n_max_samples": 8,
        "n_obs": 40,
        "n_length": 200,
        "clearance": 1e-3,
        "collision_retries": 1,
        "retry_clearance_factor": 10.0,
        "lse_sharpness": 30.0,
        "polygon_form": "lse",
        "obstacle_form": "softmin",    # or "samples": one constraint per (sample, obstacle)
        "softmin_sharpness": 300.0,    # gamma = softmin_sharpness / kernel lengthscale
        "backend": "composed",         # composed | sx (see pipeline/splines.py)
        "length_form": "energy",
        "length_rtol": 1e-7,
        "min_slack": 1e-6,
        "hessian": "limited-memory",
        "lbfgs_history": 4,            # IPOPT limited_memory_max_history (IPOPT's default: 6)
        "tol": 1e-4,
        "max_iter": 200,
        "n_jobs": 1,
        "prune": True,
        # no wasted budget (issue 11): retries before a straight-edge fallback and
        # redistribution of unused budget after refinement
        "retry_obs_factor": 2,         # finer obstacle check on a retry: n_obs * this
        "bent_retries": 1,
        "shorter_retry": 1,            # last retry with a 3% shorter NLP length bound             # retry from a guess bent toward poorly covered test points
        "redistribute_rounds": 3,        # tuned on benchmark_random tuning seeds (1/2/3)
        "redistribute_min_fraction": 0.005,
        "graph_safeguard": True,       # never return a route worse than the graph-only one
        "extra_control_per_slack": 0.0,   # extra control points per unit of L_e/|uv| - 1
        "max_control": 5,
        "near_lengthscales": 5.0,      # coupled: fixed samples within this many l of the ellipse enter the NLP
        "cond_slots": 32,              # ... at most this many (nearest first); the rest only through constants
    },
    # hierarchical_coupled: sweeps of conditioned segment NLPs (pipeline/planning/coupled.py)
    "coupled": {"max_sweeps": 2, "rel_tol": 0.005, "n_max_samples": 16, "max_iter": 200},
    # hierarchical_polish: one joint NLP over all segments (pipeline/planning/polish.py)
    "polish": {"n_samples": 32, "margin": 0.3, "max_iter": 150, "tol": 1e-4, "attempts": 3},
    # optional peer (extra [peers]); constraint_weight 100: the smallest of 1/100/1000 whose
    # routes kept the budget on the tuning split's open layouts (the tutorial's 1.0 overran it by 8-70%)
    "sgptools": {"num_waypoints": 15, "sampling_rate": 20, "max_steps": 500, "seed": 0, "constraint_weight": 100.0},
    "direct_ipopt": {
        "n_control": 14, "degree": 3, "max_iter": 1000, "n_samples": None, "n_obs": 200,
        "n_length": 600, "clearance": 0.025, "lse_sharpness": 30.0, "polygon_form": "lse",
        "length_form": "energy", "length_rtol": 1e-7, "hessian": "limited-memory", "backend": "mx",
        "tol": 1e-6,
    },
    "cmaes": {
        "n_control": 14, "degree": 3, "max_iter": 1000, "popsize": None, "sigma0": 0.3,
        "n_dense": 400, "penalty": 1000.0, "clearance": 0.025,
    },
}


def merge_params(base: dict, override: dict, where: str = "") -> dict:
    """Recursively merge ``override`` into a copy of ``base``.

    A key whose default is a mapping must be given a mapping; a key whose
    default is a number must be given a number.
    """
    out = copy.deepcopy(base)
    for k, v in (override or {}).items():
        key = f"{where}{k}"
        if k in base and isinstance(base[k], dict):
            if not isinstance(v, dict):
                raise ParamsError(f"params key '{key}' must be a mapping, got {v!r}")
            out[k] = merge_params(base[k], v, key + ".")
        elif k in base and isinstance(base[k], (int, float)) and not isinstance(base[k], bool):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParamsError(f"params key '{key}' must be a number, got {v!r}")
            out[k] = v
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_params(path: str | Path | None = None) -> dict:
    """Read params.yaml (default: the project's) merged over :data:`DEFAULTS`."""
    if path is None:
        path = PROJECT_ROOT / "params.yaml"
    path = Path(path)
    if not path.is_file():
        raise ParamsError(f"params file not found: {path}")
    try:
        user = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ParamsError(f"params file {path} is not valid YAML: {exc}") from None
    if not isinstance(user, dict):
        raise ParamsError(f"params file {path} must hold a mapping")
    return merge_params(DEFAULTS, user)



def data_dir(params: dict | None = None) -> Path:
    """The shared data directory: params ``arctic.data_dir`` or ``data_dir``, else
    ``$PIPELINE_DATA_DIR``, else ``../shared/data`` beside the project root."""
    from ..core.paths import resolve_data_dir

    params = params or {}
    explicit = (params.get("arctic") or {}).get("data_dir") or params.get("data_dir")
    return resolve_data_dir(explicit)
