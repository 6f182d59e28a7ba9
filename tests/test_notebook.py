"""notebooks/routes.ipynb runs end to end against the tiny project's outputs."""
from pathlib import Path

import pytest


def test_routes_notebook_executes(tiny_outputs, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    root, _, _ = tiny_outputs
    monkeypatch.setenv("IPP_PROJECT_ROOT", str(root))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(Path(__file__).resolve().parents[1] / "notebooks" / "routes.ipynb", as_version=4)
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(Path(__file__).resolve().parents[1])}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not any(o.get("output_type") == "error" for o in outputs)
    text = "".join(str(o.get("data", {}).get("text/plain", "")) for o in outputs)
    assert "Hierarchical (ours)" in text and "(True, [])" in text
