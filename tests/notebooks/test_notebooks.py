"""Execute the notebooks (they must run top to bottom without error)."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parents[2] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_executes(path, tmp_path):
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                      for o in c.get("outputs", []))
    assert "Traceback" not in outputs
    if path.name.startswith("01-"):
        assert "[REFUTED  ] A.45" in outputs and "ERRATUM E-A.45" in outputs
        assert "'undecided': 0" in outputs
    if path.name.startswith("02-"):
        assert "in order of conservatism, all below the periodic limit: True" in outputs
        assert "each row of E is -B^T on one observer error: True" in outputs
        assert outputs.count("certified at tau_M = 0.1 s: True") == 2
        assert any(line.startswith("simulated decay rate") and line.endswith("True")
                   for line in outputs.splitlines())  # simulated decay >= certified
    if path.name.startswith("03-"):
        assert "the rewrite reproduces the loop: True" in outputs
        assert "the modal reduction is exact: True" in outputs
        assert "the certificate proves dV/dt < 0 between resets: True" in outputs
        assert "tampered certificates rejected: True" in outputs
        assert "per-follower Lyapunov structure infeasible in continuous time: True" in outputs
        assert "certified below the periodic limit: True" in outputs
        assert "every mode is Hurwitz exactly when the continuous-time loop is: True" in outputs
        assert "kappa = 1: True" in outputs
        assert "the dense certificate proves dV/dt < 0 between resets: True" in outputs
        assert "the phase terms are needed at this tau_M: True" in outputs
    if path.name.startswith("05-"):
        assert "the reduction holds: True" in outputs
        assert "Theorem 42's conclusion is refuted by the registry: True" in outputs
        assert "the simulation stays inside the certified tube: True" in outputs
        assert "radius proportional to the initial deviation: True" in outputs
        assert "no colliding scenario is certified: True" in outputs
