"""md_to_blocks: the benchmark text's Markdown as report blocks both renderers show."""
from pipeline.reporting.report import md_to_blocks, render_html, render_markdown


def test_paragraphs_lists_tables_and_headings():
    text = ("## Title\n\nFirst line\nsecond line.\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
            "**Targets:** one.\n- x: **met**\n- y: **missed**\n\n- only\n- items")
    blocks = md_to_blocks(text)
    assert blocks == [("h2", "Title"), ("p", "First line second line."), ("raw_md", "| a | b |\n|---|---|\n| 1 | 2 |"),
                      ("p", "**Targets:** one."), ("ul", ["x: **met**", "y: **missed**"]), ("ul", ["only", "items"])]
    html = render_html(blocks, "t")
    assert "<table>" in html and "<td>1</td>" in html and "<li>x: <strong>met</strong></li>" in html
    assert "<pre>" not in html
    md = render_markdown(blocks, ".")
    assert "- y: **missed**" in md and "| 1 | 2 |" in md


def test_every_benchmark_section_becomes_blocks_without_raw_text(tmp_path):
    """The benchmark text of the tests' metrics renders to HTML with no unparsed Markdown left."""
    from pipeline.reporting.benchmark_text import render_benchmark
    from tests.reporting.test_benchmark_text import _metrics

    blocks = md_to_blocks(render_benchmark(_metrics(), "Random"))
    kinds = {b[0] for b in blocks}
    assert {"h2", "p", "raw_md", "ul"} <= kinds
    html = render_html(blocks, "t")
    assert "<pre>" not in html and "| ---" not in html
