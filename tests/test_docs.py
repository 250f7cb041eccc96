"""The docs' Python: every example uses public names only, and the API page's blocks run."""

import ast
import re
import subprocess
import sys
import textwrap

import pytest
from conftest import REPO

import fuzzyslip
import fuzzyslip.cosim

PAGES = sorted((REPO / "docs").glob("*.md")) + [REPO / "README.md"]
# the public surfaces a docs example may import from: the API, the engine's own, and the
# slave-authoring classes of the math core (a plant of your own is written with them)
PUBLIC = {
    "fuzzyslip": set(fuzzyslip.__all__),
    "fuzzyslip.cosim": set(fuzzyslip.cosim.__all__),
    "fuzzyslip_models.slave": {"PlantSlave", "Signal"},
}


def python_blocks(page):
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), re.M | re.S)


def internal_names(code: str) -> list:
    """What ``code`` takes from fuzzyslip outside the public surfaces."""
    found = []
    tree = ast.parse(code)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0].startswith("fuzzyslip"):
            public = PUBLIC.get(node.module)
            found += [f"{node.module}.{a.name}" for a in node.names if public is None or a.name not in public]
        elif isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.startswith("fuzzyslip") and a.name not in PUBLIC]
        elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "fuzzyslip":
            found += [] if node.attr in PUBLIC["fuzzyslip"] else [f"fuzzyslip.{node.attr}"]
    return found


def test_the_check_finds_internal_names():
    assert internal_names("from fuzzyslip.paper.run import run_fmi\nimport fuzzyslip\nfuzzyslip.load_scenario") == [
        "fuzzyslip.paper.run.run_fmi",
        "fuzzyslip.load_scenario",
    ]
    assert internal_names("from fuzzyslip import run, Scenario\nfrom fuzzyslip.cosim import run_system") == []


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_python_example_uses_public_names_only(page):
    for code in python_blocks(page):
        assert internal_names(code) == [], f"{page.name}: {internal_names(code)}"


def test_the_api_page_runs(tmp_path, fmu_dir):
    blocks = python_blocks(REPO / "docs" / "api.md")
    assert len(blocks) >= 6
    script = tmp_path / "api_page.py"
    # as the page tells a script that runs studies to (their workers are spawned processes)
    script.write_text('if __name__ == "__main__":\n' + textwrap.indent("\n\n".join(blocks), "    "))
    env = {"FUZZYSLIP_FMU_DIR": str(fmu_dir), "MPLBACKEND": "Agg", "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "input 2 --set fuzy.gamma_v: no instance 'fuzy'" in proc.stdout
    assert (tmp_path / "case1_errors.png").exists() and (tmp_path / "paper_case1.ssp").exists()
    assert (tmp_path / "out" / "paper_case1.mcap").exists() and (tmp_path / "sweep" / "results.csv").exists()
