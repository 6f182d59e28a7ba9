"""One method-style table: every method has a label, colour, marker and line style."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from pipeline.planning.methods import METHODS  # noqa: E402
from pipeline.reporting.figures import plot_route  # noqa: E402
from pipeline.reporting.styles import METHOD_STYLES, UnknownMethodStyle, method_label, method_style  # noqa: E402
from pipeline.reporting.tables import arctic_estimation_rows  # noqa: E402


def test_every_method_has_a_complete_distinct_style():
    assert set(METHODS) <= set(METHOD_STYLES), sorted(set(METHODS) - set(METHOD_STYLES))
    styles = [method_style(m) for m in METHODS]
    for m, st in zip(METHODS, styles):
        assert st.label and st.label != m
        assert mcolors.is_color_like(st.color)
        assert st.marker in Line2D.markers and st.linestyle in Line2D.lineStyles
    # a reader tells the methods apart by label and by colour
    assert len({s.label for s in styles}) == len(styles)
    assert len({mcolors.to_hex(s.color) for s in styles}) == len(styles)


def test_a_method_without_style_is_an_error():
    with pytest.raises(UnknownMethodStyle, match="'no_such_method' has no style"):
        method_style("no_such_method")
    route = {"method": "no_such_method", "path": [[0, 0], [1, 1]], "measurements": [[0.5, 0.5]],
             "objective": 1.0, "feasible": True}
    fig, ax = plt.subplots()
    try:
        with pytest.raises(UnknownMethodStyle):
            plot_route(ax, route)
    finally:
        plt.close(fig)


def test_figures_and_tables_use_the_table():
    route = {"method": "hierarchical_polish", "path": [[0, 0], [1, 1]], "measurements": [[0.5, 0.5]],
             "objective": 1.0, "feasible": True}
    fig, ax = plt.subplots()
    plot_route(ax, route)
    line = ax.get_lines()[0]
    plt.close(fig)
    st = method_style("hierarchical_polish")
    assert mcolors.to_hex(line.get_color()) == mcolors.to_hex(st.color)
    assert line.get_label().startswith(st.label) and line.get_linestyle() == st.linestyle
    rows = arctic_estimation_rows({"B40": {"hierarchical_polish": {"feasible": True}}})
    assert rows[0]["method"] == method_label("hierarchical_polish")
