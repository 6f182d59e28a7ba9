"""The user documentation stays short, complete and about the project as it is.

The README is a start page of at most 15 kB whose pipeline table names every stage of
``dvc.yaml`` and whose usage block names every command; the command reference documents every
command and method; no documentation, code, help text or params comment speaks of the project's
own history (issue numbers, who asked, earlier releases): that belongs in ``CHANGELOG.md``.
"""
from __future__ import annotations

import re

import pytest
import yaml

from pipeline.core.paths import PROJECT_ROOT
from pipeline.planning.methods import METHODS

README = PROJECT_ROOT / "README.md"
CLI_DOC = PROJECT_ROOT / "docs" / "cli.md"
COMMANDS = ("plan", "verify", "export", "ingest", "replan", "stage")

#: Project-history talk that user-facing text must not contain.
HISTORY = re.compile(r"\bissues? ?#?\d+|\bthe lead\b|\bprevious release\b|\bsince the (?:last|previous) "
                     r"(?:session|release|run)\b|\bas the issue\b|\bthe issue asks\b", re.IGNORECASE)


def _stage_names() -> list[str]:
    stages = yaml.safe_load((PROJECT_ROOT / "dvc.yaml").read_text())["stages"]
    return [f"{name}@CASE" if "foreach" in st else name for name, st in stages.items()]


def test_readme_is_a_short_start_page():
    size = len(README.read_bytes())
    assert size <= 15_000, f"README.md is {size} bytes; move details to docs/"


def test_readme_pipeline_table_names_every_stage():
    text = README.read_text(encoding="utf-8")
    table = text[text.index("## Pipeline"):text.index("## Planning your own cruise")]
    rows = {m.group(1) for m in re.finditer(r"^\| `([\w@]+)` \|", table, re.MULTILINE)}
    assert rows == set(_stage_names())


def test_readme_usage_and_command_reference_cover_every_command_and_method():
    readme, cli = README.read_text(encoding="utf-8"), CLI_DOC.read_text(encoding="utf-8")
    usage = readme[readme.index("## Usage"):readme.index("## File formats")]
    for c in COMMANDS:
        assert f"python -m pipeline {c}" in usage, c
        assert re.search(rf"^## `{c}`", cli, re.MULTILINE), c
    for m in METHODS:
        assert f"`{m}`" in usage and f"`{m}`" in cli, m


def _user_facing_files():
    yield from (PROJECT_ROOT / p for p in ("README.md", "params.yaml", "dvc.yaml"))
    for d, suffixes in (("docs", (".md", ".rst", ".py")), ("pipeline", (".py",)), ("benchmarks", (".py", ".md")),
                        ("tests", (".py",)), ("notebooks", (".ipynb",))):
        for p in sorted((PROJECT_ROOT / d).rglob("*")):
            if p.suffix in suffixes and not {"_build", "_autosummary"} & set(p.parts) and p.name != "test_docs.py":
                yield p


def test_no_project_history_talk():
    found = [f"{p.relative_to(PROJECT_ROOT)}:{i}: {m.group(0)!r}"
             for p in _user_facing_files() if p.is_file()
             for i, line in enumerate(p.read_text(encoding="utf-8", errors="replace").splitlines(), 1)
             for m in HISTORY.finditer(line)]
    assert not found, "project-history talk (keep it in CHANGELOG.md):\n" + "\n".join(found)


@pytest.mark.parametrize("text, hit", [("the targets of issue 11", True), ("as the issue asks", True),
                                       ("the lead's map", True), ("since the previous release", True),
                                       ("an issue with the file", False), ("the leading block", False)])
def test_the_history_check_tells_talk_from_text(text, hit):
    assert bool(HISTORY.search(text)) == hit
