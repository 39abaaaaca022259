"""The notebook runs end to end (on a smaller grid than its default)."""

import os

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

HERE = os.path.dirname(__file__)
NOTEBOOK = os.path.join(HERE, "..", "notebooks", "sand_ripples.ipynb")


def test_sand_ripples_notebook_executes(monkeypatch):
    monkeypatch.setenv("INFMCM_NOTEBOOK_SMALL", "1")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": os.path.dirname(NOTEBOOK)}})
    client.execute()
    outputs = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    )
    assert "case 2: residual risk" in outputs
    assert "residual risk, validated" in outputs
    images = sum(1 for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {}))
    assert images >= 5  # sensor, ripple function, three coverage maps
