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
    for line in CONCLUSIONS.get(path.name[:3], ()):
        assert f"{line}: True" in outputs, line


#: The conclusions each notebook prints as ``<conclusion>: True`` (by the number of its name).
CONCLUSIONS = {
    "03-": ("the rewrite reproduces the loop", "the modal reduction is exact",
            "the certificate proves dV/dt < 0 between resets", "tampered certificates rejected",
            "per-follower Lyapunov structure infeasible in continuous time",
            "certified below the periodic limit",
            "every mode is Hurwitz exactly when the continuous-time loop is", "kappa = 1",
            "the dense certificate proves dV/dt < 0 between resets",
            "the phase terms are needed at this tau_M"),
    "04-": ("both Theorem 29 thresholds recomputed from beta, K and lambda",
            "the thesis's gains (10, 0.7, 1.6) lie outside Theorem 29's region",
            "V_o jumps at a switching (E-B.9), by at most N",
            "each row of J_pq copies one entry of xi_p (or is 0 for a new leader link)",
            "the certified threshold is below 10 s",
            "the certified threshold is at least 10^7 times below the corrected Theorem 29",
            "mu is the generalised eigenvalue of the jump",
            "tau_a* = ln(mu) / (2 alpha), mu the largest mu_pq",
            "new links start from the sender's self-estimate",
            "new links are sampled at their activation (z = 0)", "the state jumps by J_pq",
            "every run stays inside the certified envelope", "run 0 reproduced",
            "the reconstructed envelope is envelope_ratios'",
            "the average dwell time bound lies above the run's envelope",
            "the envelope holds below the threshold too"),
    "05-": ("the reduction holds", "Theorem 42's conclusion is refuted by the registry",
            "the simulation stays inside the certified tube",
            "radius proportional to the initial deviation", "no colliding scenario is certified"),
}
