"""Every number in ``docs/results.md`` is a value of a file in ``metrics/``: none is typed by hand.

``docs/results.md`` is written by the ``report`` stage from the metrics of the last ``dvc repro``.
Each number printed there must match, at its printed precision (half a unit of its last digit), a
number in a metrics file: a numeric value, or a number inside a string value (labels, formatted
table rows, the budgets' keys), possibly times 100 (a percentage, or planning units printed in km:
1 unit = 100 km). Signs are compared by magnitude ("25% below" prints the goal -0.25).

Not checked: dates and times, code spans, numbers inside words or identifiers (``NSIDC-0081``,
``EPSG:3413``, ``x86_64``, ``B9``), version strings, and the labels of the interval level
(``95% CI``) and of the distance in length scales (``2 l``), which are method constants.
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from pipeline.core.paths import PROJECT_ROOT

RESULTS = PROJECT_ROOT / "docs" / "results.md"
METRICS = PROJECT_ROOT / "metrics"

#: a number that stands on its own: not part of a word, an identifier, a date, a time or a version
_NUMBER = re.compile(r"(?<![\w.\-+/:@#])([-+]?)(\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)(?![\w\-/:]|\.\w)")
#: spans whose numbers are not results: code spans, interval-level and length-scale labels
_SKIP = re.compile(r"`[^`]*`|\b\d+% (?:CI|bootstrap|interval)|\b\d+ l\b")
#: the factors a printed number may carry: a fraction printed as a percentage, planning units as km
FACTORS = (1.0, 100.0)


def printed_numbers(text: str) -> list[tuple[int, str, float, float]]:
    """``(line, token, value, tolerance)`` of every number of ``text``; the tolerance is half a unit
    of the token's last printed digit (``"0.0784"``: 5e-5, ``"3781"``: 0.5, ``"2.1e-09"``: 5e-11)."""
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        line = _SKIP.sub(" ", line)
        for m in _NUMBER.finditer(line):
            token = m.group(2)
            mant, _, exp = token.lower().partition("e")
            decimals = len(mant.partition(".")[2])
            tol = 0.5 * 10.0 ** (-decimals) * 10.0 ** (int(exp) if exp else 0)
            out.append((i, m.group(0), abs(float(token)), tol))
    return out


def metrics_numbers(dirs) -> list[float]:
    """Every number in the JSON files under ``dirs``: numeric values and the numbers inside string
    values, as magnitudes (sorted)."""
    found: set[float] = set()

    def walk(v):
        if isinstance(v, bool) or v is None:
            return
        if isinstance(v, (int, float)):
            if math.isfinite(v):
                found.add(abs(float(v)))
        elif isinstance(v, str):
            found.update(x[2] for x in printed_numbers(v))
        elif isinstance(v, dict):
            for k, x in v.items():
                walk(k)
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)

    for d in dirs:
        for p in sorted(Path(d).rglob("*.json")):
            walk(json.loads(p.read_text(encoding="utf-8")))
    return sorted(found)


def untraceable(text: str, values: list[float]) -> list[str]:
    """The numbers of ``text`` that no value of ``values`` (times a factor of :data:`FACTORS`) rounds to."""
    import bisect

    bad = []
    for line, token, x, tol in printed_numbers(text):
        tol = tol * (1 + 1e-9) + 1e-12
        ok = False
        for f in FACTORS:
            lo = bisect.bisect_left(values, (x - tol) / f)
            if lo < len(values) and values[lo] * f <= x + tol:
                ok = True
                break
        if not ok:
            bad.append(f"line {line}: {token}")
    return bad


def test_committed_results_page_numbers_are_in_metrics():
    if not RESULTS.is_file():
        pytest.skip(f"{RESULTS.relative_to(PROJECT_ROOT)} does not exist yet: the report stage of dvc repro "
                    "writes it")
    bad = untraceable(RESULTS.read_text(encoding="utf-8"), metrics_numbers([METRICS]))
    assert not bad, "numbers in docs/results.md that no file in metrics/ holds:\n" + "\n".join(bad)


def test_the_parser_reads_what_the_page_prints():
    text = ("Budgets: 4000 km, 6500 km; -22.8% [-32.8, +15.4]; p = 2.1e-09; J 0.0784.\n"
            "NSIDC-0081, 2024-08-20, EPSG:3413, x86_64, Python 3.11.7, `dvc repro 40`, B9, 50m, 12:00; "
            "mean [95% CI]; within 2 l")
    got = [(tok, x) for _, tok, x, _ in printed_numbers(text)]
    assert got == [("4000", 4000.0), ("6500", 6500.0), ("-22.8", 22.8), ("-32.8", 32.8), ("+15.4", 15.4),
                   ("2.1e-09", 2.1e-09), ("0.0784", 0.0784)]
    tols = [t for *_, t in printed_numbers("0.0784 3781 2.1e-09 22.8")]
    assert tols == pytest.approx([5e-5, 0.5, 5e-11, 0.05])


def test_the_check_finds_a_number_typed_by_hand():
    values = sorted({0.078394868, 0.2276, 40.0, 0.7})
    assert untraceable("weighted RMSE 0.0784 (-22.8%), 4000 km, length scale 70 km", values) == []
    assert untraceable("weighted RMSE 0.0791", values) == ["line 1: 0.0791"]
    assert untraceable("length scale 75 km", values) == ["line 1: 75"]


def test_the_report_stage_writes_only_traceable_numbers(tiny_outputs):
    """On the tiny project the report stage's results page passes the check against the metrics it
    read (the tiny project's and the resource records), and fails once one number is edited by hand."""
    from pipeline.stages import RESOURCES_DIR
    from pipeline.stages.report import run_report

    root, params, _ = tiny_outputs
    run_report(params)
    text = (root / "docs" / "results.md").read_text(encoding="utf-8")
    dirs = [root / "metrics", PROJECT_ROOT / RESOURCES_DIR]
    values = metrics_numbers(dirs)
    numbers = printed_numbers(text)
    assert len(numbers) > 100
    assert untraceable(text, values) == []
    # edit one printed result: a weighted RMSE of the estimation table, to a value no metric holds
    line, token, x, tol = next(n for n in numbers if re.fullmatch(r"0\.\d{4}", n[1]))
    typed = next(t for t in (f"{x + k * 1e-4:.4f}" for k in range(1, 1000)) if untraceable(t, values))
    lines = text.splitlines()
    lines[line - 1] = lines[line - 1].replace(token, typed, 1)
    assert untraceable("\n".join(lines), values) == [f"line {line}: {typed}"]
