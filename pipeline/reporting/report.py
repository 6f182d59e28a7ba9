"""The Arctic cruise report: one document as Markdown and as self-contained HTML.

A report is a list of blocks built from metrics and figure files (no number is
typed by hand); :func:`render_markdown` and :func:`render_html` render the same
blocks. HTML embeds every image as base64, so the file stands alone.

Blocks: ``("h1"|"h2"|"h3", text)``, ``("p", text)``, ``("ul", [items])``,
``("table", rows, caption)`` (rows: dicts with the same keys),
``("figure", png_path, caption)``, ``("code", text)``, ``("raw_md", text)``
(Markdown included as is, e.g. another stage's table; in HTML it is shown as
preformatted text unless it is a simple pipe table, which is converted).
"""
from __future__ import annotations

import base64
import html
import os
from pathlib import Path

from .tables import format_table

__all__ = ["md_to_blocks", "render_markdown", "render_html", "md_table_to_rows"]


def _rel(path: str | Path, base: Path) -> str:
    try:
        return os.path.relpath(Path(path).resolve(), base.resolve())
    except ValueError:
        return str(path)


def render_markdown(blocks: list, base_dir: str | Path) -> str:
    """Markdown text; image links are relative to ``base_dir`` (the report's folder)."""
    base = Path(base_dir)
    out = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2", "h3"):
            out.append("#" * int(kind[1]) + " " + b[1])
        elif kind == "p":
            out.append(b[1])
        elif kind == "ul":
            out.append("\n".join(f"- {it}" for it in b[1]))
        elif kind == "table":
            rows, caption = b[1], b[2] if len(b) > 2 else ""
            out.append(format_table(rows, "md", caption).rstrip("\n") if rows else "(no rows)")
        elif kind == "figure":
            out.append(f"![{b[2]}]({_rel(b[1], base)})\n\n*{b[2]}*")
        elif kind == "code":
            out.append("```\n" + b[1].rstrip("\n") + "\n```")
        elif kind == "raw_md":
            out.append(b[1].rstrip("\n"))
        else:
            raise ValueError(f"unknown report block {kind!r}")
    return "\n\n".join(out) + "\n"


def md_to_blocks(text: str) -> list:
    """Simple Markdown (paragraphs, ``- `` lists, pipe tables, ``#`` headings, separated by
    blank lines) as report blocks, so that both renderers show it: a table becomes a
    ``raw_md`` block of its own, a list a ``ul`` block, anything else a ``p`` block."""
    blocks: list = []
    for chunk in (c.strip("\n") for c in text.split("\n\n")):
        lines = [ln for ln in chunk.splitlines() if ln.strip()]
        if not lines:
            continue
        if all(ln.lstrip().startswith("|") for ln in lines):
            blocks.append(("raw_md", "\n".join(lines)))
            continue
        if len(lines) == 1 and lines[0].startswith("#"):
            level = min(len(lines[0]) - len(lines[0].lstrip("#")), 3)
            blocks.append((f"h{level}", lines[0].lstrip("#").strip()))
            continue
        run: list[str] = []                 # consecutive lines of one kind: list items or text
        for ln in lines + [None]:
            if run and (ln is None or ln.startswith("- ") != run[0].startswith("- ")):
                blocks.append(("ul", [r[2:] for r in run]) if run[0].startswith("- ")
                              else ("p", " ".join(r.strip() for r in run)))
                run = []
            if ln is not None:
                run.append(ln)
    return blocks


def md_table_to_rows(text: str) -> tuple[str, list[list[str]]]:
    """Split simple Markdown (caption paragraph + one pipe table) into caption and cell rows."""
    lines = [ln for ln in text.strip().splitlines()]
    table = [ln for ln in lines if ln.strip().startswith("|")]
    caption = " ".join(ln for ln in lines if ln.strip() and not ln.strip().startswith("|"))
    rows = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in table]
    rows = [r for r in rows if not all(set(c) <= set("-: ") for c in r)]
    return caption, rows


def _html_table(header: list[str], cells: list[list[str]], caption: str = "") -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in cells)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _inline(text: str) -> str:
    """Escape, then render ``code`` and **bold** spans."""
    import re

    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", t)


_CSS = """body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:60rem;margin:2rem auto;
padding:0 1rem;line-height:1.45;color:#222}table{border-collapse:collapse;margin:1rem 0;font-size:.85rem}
th,td{border-bottom:1px solid #ccc;padding:.25rem .5rem;text-align:right}th:first-child,td:first-child,
th:nth-child(2),td:nth-child(2){text-align:left}caption{caption-side:top;text-align:left;font-size:.85rem;
color:#444;padding-bottom:.3rem}figure{margin:1.5rem 0}figure img{max-width:100%}figcaption{font-size:.85rem;
color:#444}pre{background:#f5f5f5;padding:.6rem;overflow-x:auto}code{background:#f5f5f5;padding:0 .2rem}"""


def render_html(blocks: list, title: str) -> str:
    """Self-contained HTML: the same blocks, images embedded as base64 PNG."""
    from .tables import _fmt

    parts = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2", "h3"):
            parts.append(f"<{kind}>{html.escape(b[1])}</{kind}>")
        elif kind == "p":
            parts.append(f"<p>{_inline(b[1])}</p>")
        elif kind == "ul":
            parts.append("<ul>" + "".join(f"<li>{_inline(it)}</li>" for it in b[1]) + "</ul>")
        elif kind == "table":
            rows, caption = b[1], b[2] if len(b) > 2 else ""
            if rows:
                cols = list(rows[0])
                parts.append(_html_table(cols, [[_fmt(r[c]) for c in cols] for r in rows], caption))
        elif kind == "figure":
            p = Path(b[1])
            if p.is_file():
                data = base64.b64encode(p.read_bytes()).decode("ascii")
                parts.append(f'<figure><img alt="{html.escape(b[2])}" src="data:image/png;base64,{data}">'
                             f"<figcaption>{_inline(b[2])}</figcaption></figure>")
            else:
                parts.append(f"<p><em>missing figure {html.escape(str(p))}</em></p>")
        elif kind == "code":
            parts.append(f"<pre><code>{html.escape(b[1])}</code></pre>")
        elif kind == "raw_md":
            caption, rows = md_table_to_rows(b[1])
            if len(rows) >= 2:
                parts.append(_html_table(rows[0], rows[1:], caption))
            else:
                parts.append(f"<pre>{html.escape(b[1])}</pre>")
        else:
            raise ValueError(f"unknown report block {kind!r}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")
