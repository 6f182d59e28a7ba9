"""How every planning method looks in figures and tables: label, colour, marker, line style.

The one table of method styles: every figure and table names and draws a
method through :func:`method_style` (or :func:`method_label`), and a method
without an entry is an error (:class:`UnknownMethodStyle`), never a black line
with its raw key as label. A test checks that every method of
:data:`pipeline.planning.methods.METHODS` has an entry. Adding a method is one
line in :data:`METHOD_STYLES`.

Colours: Okabe-Ito (colour-blind safe) for the paper's four methods, Paul Tol's
"muted" scheme (also colour-blind safe) for the others.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MethodStyle", "METHOD_STYLES", "UnknownMethodStyle", "method_style", "method_label"]


@dataclass(frozen=True)
class MethodStyle:
    """How one method is shown.

    ``label``: the name a reader understands (legends, table rows); ``color``: a
    matplotlib colour; ``marker``: a matplotlib marker for its points; ``linestyle``:
    a matplotlib line style for a route the verifier accepted (a rejected one is
    drawn dotted or dashed whatever its style).
    """

    label: str
    color: str
    marker: str
    linestyle: str = "-"


#: Method name -> :class:`MethodStyle`.
METHOD_STYLES = {
    "hierarchical": MethodStyle("Hierarchical (ours)", "#D55E00", "o"),
    "hierarchical_coupled": MethodStyle("Hierarchical, coupled segments (ours)", "#882255", "s"),
    "hierarchical_polish": MethodStyle("Hierarchical + joint polish (ours)", "#332288", "D"),
    "graph": MethodStyle("Graph only", "#0072B2", "^"),
    "direct_ipopt": MethodStyle("CasADi-IPOPT (direct)", "#009E73", "v"),
    "cmaes": MethodStyle("CMA-ES", "#CC79A7", "P"),
    "sgptools": MethodStyle("SGP-Tools ContinuousSGP (peer)", "#999933", "X"),
}


class UnknownMethodStyle(KeyError):
    """A method has no entry in :data:`METHOD_STYLES`."""

    def __str__(self) -> str:
        return self.args[0]


def method_style(method: str) -> MethodStyle:
    """The :class:`MethodStyle` of ``method``; :class:`UnknownMethodStyle` when it has none."""
    try:
        return METHOD_STYLES[method]
    except KeyError:
        raise UnknownMethodStyle(f"method {method!r} has no style; add it to "
                                 f"pipeline.reporting.styles.METHOD_STYLES") from None


def method_label(method: str) -> str:
    """The reader-facing name of ``method`` (:attr:`MethodStyle.label`)."""
    return method_style(method).label
