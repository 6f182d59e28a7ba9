"""Typed configuration: the base of every parameter model and the one error format.

Every section of ``params.yaml`` is a :class:`StrictModel` (pydantic v2):
unknown keys, wrong types, out-of-range values and unknown choices are
rejected when the file is read, never at the point of use. A
:class:`pydantic.ValidationError` becomes one line per problem through
:func:`describe_validation_error`, e.g.::

    params.yaml: refinement.backend must be one of 'composed', 'mx', 'sx'; got 'composd'
    params.yaml: refinement: unknown key 'n_contorl'; did you mean 'n_control'?

Numbers: YAML 1.1 reads ``1e9`` (no dot) as a string, so :data:`Float` and
:data:`Int` accept numeric strings; booleans are never numbers.
"""
from __future__ import annotations

import math
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ConfigDict, ValidationError

from .schema import did_you_mean as _closest

__all__ = ["StrictModel", "Float", "Int", "finite_number", "whole_number", "describe_validation_error",
           "did_you_mean", "deep_merge", "rule_error", "check_rule", "MAX_SOLVER_ITER", "MAX_TIME_LIMIT_S"]

#: Upper bound of every iteration count (IPOPT reads a C int; 1e5 L-BFGS iterations are
#: already hours): a larger value is an error when params are read, never a failed solve.
MAX_SOLVER_ITER = 100_000
#: Upper bound of every wall-clock limit (s): one week.
MAX_TIME_LIMIT_S = 7 * 24 * 3600.0


def did_you_mean(key: str, allowed) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``allowed`` to ``key``, else ``""``."""
    close = _closest(key, allowed)
    return f"; did you mean '{close}'?" if close else ""


def _number(v: Any) -> Any:
    if isinstance(v, bool):
        raise ValueError("must be a number, not a boolean")
    if isinstance(v, str):
        try:
            f = float(v.strip())
        except ValueError:
            raise ValueError("must be a number") from None
        return int(f) if f.is_integer() and "." not in v and "e" not in v.lower() else f
    return v


def finite_number(v: Any) -> Any:
    """The validator of :data:`Float`: ``v`` as a number (numeric strings read), refused
    (:class:`ValueError`) when a boolean, not a number or not finite."""
    v = _number(v)
    if isinstance(v, int) and abs(v) > 1e308:           # float(v) would overflow
        raise ValueError("must have magnitude <= 1e308")
    if isinstance(v, float) and not math.isfinite(v):
        raise ValueError("must be finite")
    return v


def whole_number(v: Any) -> Any:
    """The validator of :data:`Int`: ``v`` as an int (``1e3`` and ``3.0`` read as 1000 and 3),
    refused (:class:`ValueError`) when a boolean, not a number or not whole."""
    v = _number(v)
    if isinstance(v, float):
        if not v.is_integer():
            raise ValueError("must be a whole number")
        v = int(v)
    if isinstance(v, int) and not -2**63 <= v < 2**63:
        raise ValueError("must be a 64-bit integer (magnitude < 2**63)")
    return v


#: A finite float (YAML ``1e9`` strings accepted; booleans rejected).
Float = Annotated[float, BeforeValidator(finite_number)]
#: An integer (``1e3`` accepted when whole; booleans rejected).
Int = Annotated[int, BeforeValidator(whole_number)]


class StrictModel(BaseModel):
    """Frozen pydantic model that forbids unknown keys and validates defaults."""

    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def rule_error(key: str, value: Any, rule: str):
    """The error a cross-field rule raises from a model validator: reported by
    :func:`describe_validation_error` as ``SOURCE: SECTION.KEY = VALUE: RULE``."""
    from pydantic_core import PydanticCustomError

    return PydanticCustomError("params_rule", "{rule}", {"key": key, "value": value, "rule": rule})


def check_rule(ok: bool, key: str, value: Any, rule: str) -> None:
    """Raise :func:`rule_error` unless ``ok``."""
    if not ok:
        raise rule_error(key, value, rule)


def _rule(err: dict) -> str:
    t, ctx = err["type"], err.get("ctx") or {}
    if t == "literal_error":
        return f"must be one of {ctx.get('expected', '')}"
    if t in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[t]
        bound = next(iter(v for k, v in ctx.items() if k in ("gt", "ge", "lt", "le")), "")
        return f"must be {op} {bound}"
    if t in ("model_type", "model_attributes_type", "dict_type"):
        return "must be a mapping"
    if t in ("list_type", "tuple_type"):
        return "must be a list"
    if t in ("too_short", "too_long"):
        return err["msg"].lower()
    if t == "value_error":
        return err["msg"].removeprefix("Value error, ")
    if t in ("int_type", "int_parsing", "int_from_float"):
        return "must be an integer"
    if t in ("float_type", "float_parsing", "finite_number"):
        return "must be a number"
    if t in ("string_type",):
        return "must be a string"
    if t in ("bool_type", "bool_parsing"):
        return "must be true or false"
    return err["msg"][0].lower() + err["msg"][1:]


def describe_validation_error(exc: ValidationError, source: str, model: type[BaseModel] | None = None) -> str:
    """One line per problem: ``SOURCE: KEY RULE; got VALUE`` (unknown keys with a suggestion)."""
    lines = []
    for err in exc.errors():
        loc = [str(p) for p in err["loc"] if not (isinstance(p, str) and p.startswith("function-"))]
        # tagged unions and Annotated wrappers add non-key parts; keep field names and indices
        loc = [p for p in loc if p not in ("float", "int", "str", "list", "dict")]
        if err["type"] == "extra_forbidden":
            key, parent = loc[-1], loc[:-1]
            allowed = _fields_at(model, parent) if model is not None else []
            where = ".".join(parent)
            lines.append(f"{source}: {where + ': ' if where else ''}unknown key '{key}'{did_you_mean(key, allowed)}")
            continue
        if err["type"] == "params_rule":
            ctx = err.get("ctx") or {}
            key = ".".join([*loc, ctx.get("key", "")]).strip(".")
            lines.append(f"{source}: {key} = {_short(ctx.get('value'))}: {ctx.get('rule', err['msg'])}")
            continue
        where = ".".join(loc) or "(top level)"
        lines.append(f"{source}: {where} {_rule(err)}; got {_short(err.get('input'))}")
    return "\n".join(lines)


def _short(v: Any) -> str:
    """``repr(v)``, at most 60 characters (a 400-digit integer is not repeated in full)."""
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _fields_at(model: type[BaseModel], path: list[str]) -> list[str]:
    """Field names of the sub-model reached from ``model`` along ``path`` (best effort)."""
    m: Any = model
    for p in path:
        f = getattr(m, "model_fields", {}).get(p)
        if f is None:
            return []
        m = f.annotation
    return list(getattr(m, "model_fields", {}))


def deep_merge(base: dict, over: dict) -> dict:
    """``over`` merged into a copy of ``base``, recursing into mappings present in both."""
    out = dict(base)
    for k, v in (over or {}).items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = deep_merge(out[k], v)
        else:
            out[k] = v
    return out

