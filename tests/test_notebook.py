"""examples/quickstart.ipynb runs from top to bottom in a real Jupyter kernel (nbclient)."""

import shutil

import nbformat
from conftest import REPO
from nbclient import NotebookClient

NOTEBOOK = REPO / "examples" / "quickstart.ipynb"


def test_the_quickstart_notebook_runs(tmp_path, fmu_dir, monkeypatch):
    monkeypatch.setenv("FUZZYSLIP_FMU_DIR", str(fmu_dir))  # the kernel inherits it: the session's FMUs
    monkeypatch.delenv("MPLBACKEND", raising=False)  # the kernel's inline backend: figures as PNG outputs
    copy = tmp_path / NOTEBOOK.name
    shutil.copy(NOTEBOOK, copy)
    notebook = nbformat.read(copy, as_version=4)
    assert not any(cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code"), (
        "the notebook is committed without outputs"
    )
    NotebookClient(
        notebook,
        timeout=600,
        kernel_name="python3",
        record_timing=True,
        resources={"metadata": {"path": str(tmp_path)}},
    ).execute()
    nbformat.write(notebook, tmp_path / "executed.ipynb")
    outputs = [cell.outputs for cell in notebook.cells if cell.cell_type == "code"]
    assert not any(o.get("output_type") == "error" for cell in outputs for o in cell)
    figures = sum(1 for cell in outputs for o in cell if "image/png" in o.get("data", {}))
    assert figures == 3, figures  # both cases' errors, one run's plot(), the sweep
    assert (tmp_path / "out" / "quickstart" / "sweep" / "results.csv").exists()
