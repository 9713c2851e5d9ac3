"""``sim-validate validate`` (issue #10, items 2-6): progress only on a terminal, which
certificate each field refers to, the τ_m default of the embedded example, byte-identical
seeded JSON whatever ``--jobs``, and no NaN in any JSON.  The worker management (a failing
or killed worker, a resumed or interrupted campaign) is tested in ``tests/test_campaign.py``.
"""

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from cli_runner import run_cli
from scipy.linalg import expm

import sim_validate.validate as validate_module
from sim_validate.cli import main
from sim_validate.model import Gains
from sim_validate.scenario import Scenario, random_initial_state
from sim_validate.schedule import periodic_schedule
from sim_validate.signals import LeaderInput
from sim_validate.simulate import simulate
from sim_validate.validate import DECAY_RTOL, decay_consistent, validate
from synth.certify.loop import consensus_loop
from synth.certify.network import certify_network
from synth.examples import example_text, load_example
from synth.fileio import dumps_json
from synth.theorem24 import theorem24

GAINS = ["--theta", "13", "--lambda", "1.2", "--cbar", "1"]
#: A short, fast validation (4 runs of 5 s; tolerance 0.1 so that 5 s runs pass).
SHORT = ["--runs", "4", "--duration", "5", "--tolerance", "0.1"]
#: The example's sampling bounds, given explicitly (the default is the subject of item 4 only).
SAMPLING = ["--tau-M", "0.1", "--tau-m", "0.01"]
COMMAND = [sys.executable, "-m", "sim_validate.cli", "validate", "thesis-fig-2.3"]


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


@pytest.fixture(scope="module")
def fig23():
    return load_example("thesis-fig-2.3")


# -- item 2: progress ------------------------------------------------------------------------

@pytest.fixture
def run_with_pty_stderr(run_on_terminal):
    """Run the command with a pseudo-terminal as stderr; return (status, stdout, stderr)."""

    def run(argv):
        code, out, err = run_on_terminal(argv, timeout=300, env={**os.environ, "TERM": "xterm"})
        return code, out.encode(), err

    return run


def test_no_progress_when_stderr_is_not_a_terminal():
    proc = subprocess.run([*COMMAND, *GAINS, *SAMPLING, *SHORT, "--jobs", "2"],
                          capture_output=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == b""  # no bar, no carriage return, no timing line
    assert b"4/4 runs passed" in proc.stdout


def test_progress_line_on_a_terminal(run_with_pty_stderr):
    code, out, err = run_with_pty_stderr([*COMMAND, *GAINS, *SAMPLING, *SHORT, "--jobs",
                                          "2"])
    assert code == 0, err
    # the tqdm bar of synth.progress over the runs (not the former hand-made "[###...]")
    assert re.search(r"sim-validate validate:\s+\d+%\|", err), err
    assert "/4 [" in err and "run" in err
    assert "sim-validate validate: 4 runs in " in err  # the timing goes to the terminal only
    assert b"4/4 runs passed" in out


def test_quiet_draws_nothing_on_a_terminal(run_with_pty_stderr):
    code, out, err = run_with_pty_stderr([*COMMAND, *GAINS, *SAMPLING, *SHORT, "--jobs",
                                          "1", "--quiet"])
    assert code == 0, err
    assert err == ""
    assert b"4/4 runs passed" in out


# -- item 3: which certificate ---------------------------------------------------------------

def test_certificate_engine_and_theorem24_region_are_separate(capsys, fig23):
    # (13, 1.2, 1) at tau_M = 0.1 s: certified by the engine (as synth certify says), outside
    # Theorem 24's region; the former single "certified": false meant the latter
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", *GAINS, *SHORT, "--jobs", "1",
                         "--json")
    assert code == 0, err
    d = json.loads(out)
    assert "certified" not in d  # no field that does not say which certificate it is
    c, r = d["certificate"], d["theorem24_region"]
    engine = certify_network(fig23, 13.0, 1.2, 1.0, 0.1, 0.01, decay=True)
    assert c["engine"] == "sampled-data LMI" and c["method"] == "auto (wirtinger for 6 block(s))"
    assert c["certified"] is engine.certified is True  # computed by the engine, not typed
    assert c["margin"] == engine.margin and c["decay_rate"] == engine.decay_rate
    # the rate compared with the certified one: Σ||e_i|| with the cascade's transient
    # (1 + t)^(d-1) removed (d = 7 on Figure 2.3), the same number the JSON reports
    assert c["cascade_depth"] == 7
    assert c["measured_worst_decay_rate"] == d["worst_adjusted_rate"]
    assert c["decay_rtol"] == DECAY_RTOL
    assert c["decay_consistent"] is (d["worst_decay_rate"]
                                     >= (1 - DECAY_RTOL) * engine.decay_rate) is True
    thm = theorem24(fig23, 0.1, tau_m=0.01)
    assert r["inside"] is thm.is_admissible(13.0, 1.2, 1.0) is False
    assert r["theta_max"] == thm.values["theta_max"] and "(2.20)" in r["conditions"]
    assert r["bound_2_23"] is None and "only inside its region" in r["bound_2_23_note"]
    # the human report says the same in words
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", *GAINS, *SHORT, "--jobs", "1")
    assert code == 0
    assert ("certificate engine (sampled-data LMI, auto (wirtinger for 6 block(s))): certified"
            in out)
    assert f"certified decay rate {engine.decay_rate:.4g} 1/s" in out and "consistent" in out
    assert "Theorem 24 region (2.20)-(2.22): outside" in out and "not checked" in out


def test_engine_verdict_not_certified_is_reported(capsys, fig23):
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", "--theta", "0.3", "--lambda",
                         "1.2", "--cbar", "1", "--runs", "1", "--duration", "2", "--jobs", "1",
                         "--no-bound", "--json")
    d = json.loads(out)
    engine = certify_network(fig23, 0.3, 1.2, 1.0, 0.1, 0.01)
    assert d["certificate"]["certified"] is engine.certified is False
    assert d["certificate"]["decay_rate"] is None
    assert d["certificate"]["decay_consistent"] is None
    assert d["theorem24_region"] == {"evaluated": False, "reason": "--no-bound"}


def test_inside_theorem24_region_checks_the_bound(capsys, fig23):
    g = theorem24(fig23, 0.1, tau_m=0.01).gains
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", "--theta", repr(g["theta"]),
                         "--lambda", repr(g["lambda"]), "--cbar", repr(g["cbar"]), "--runs",
                         "2", "--duration", "2", "--tolerance", "1", "--jobs", "1",
                         "--no-certificate", "--json")
    assert code == 0, err
    r = json.loads(out)["theorem24_region"]
    assert r["inside"] is True and r["decay_rate"] == g["lambda"] / 8
    assert r["bound_2_23"]["applies"] and r["bound_2_23"]["violations"] == 0


def test_measured_decay_below_the_certified_rate_is_inconsistent_exit_3(capsys, monkeypatch):
    # a certificate claiming more than the runs show must not pass silently
    real = validate_module.certificate_summary

    def inflated(*args, **kwargs):
        c = real(*args, **kwargs)
        c["decay_rate"] = 10.0
        return c

    monkeypatch.setattr(validate_module, "certificate_summary", inflated)
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", *GAINS, *SHORT, "--jobs", "1")
    assert code == 3 and "INCONSISTENT" in out


def test_decay_consistent():
    assert decay_consistent(1.0, 0.81) is True and decay_consistent(1.0, 0.79) is False
    assert decay_consistent(None, 0.5) is None and decay_consistent(0.5, None) is None


def test_decay_tolerance_covers_the_estimator_error_where_the_rate_is_exact(fig23):
    # synchronous periodic sampling with period h: the exact asymptotic rate is
    # -log(spectral radius of the monodromy matrix)/h.  A run decaying at exactly that rate
    # must never be called inconsistent: its estimate is >= (1 - DECAY_RTOL) x exact (it is
    # in fact 5-32 % above: the window opens while faster modes still contribute, see
    # DECAY_RTOL); the upper bound only pins that documented bias
    system = consensus_loop(fig23, 13.0, 1.2, 1.0)
    n = system.n
    for h in (0.05, 0.1):
        rho = max(abs(np.linalg.eigvals(expm(system.flow * h)[:n, :n])))
        exact = -math.log(rho) / h
        for seed in range(3):
            r, v = random_initial_state(fig23.N, 1, seed)
            sc = Scenario([fig23], Gains(13.0, 1.2, 1.0), 0.0, h * (1 + 1e-9), 20.0, 0.05,
                          np.zeros(1), np.zeros(1), LeaderInput.zero(), r, v,
                          schedule=periodic_schedule(fig23, h, horizon=20.0))
            estimate = simulate(sc).decay_rate()
            assert decay_consistent(exact, estimate), (h, seed, estimate, exact)
            assert exact <= estimate <= 1.35 * exact, (h, seed, estimate, exact)


# -- item 4: tau_m default -------------------------------------------------------------------

def test_tau_m_and_tau_M_default_to_the_example(capsys):
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", *GAINS, "--runs", "1",
                         "--duration", "1", "--tolerance", "1", "--jobs", "1",
                         "--no-certificate", "--no-bound", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["sampling"] == {"tau_m": 0.01, "tau_M": 0.1,
                             "tau_m_source": "example thesis-fig-2.3",
                             "tau_M_source": "example thesis-fig-2.3"}
    assert d["tau_m"] == 0.01 and d["tau_M"] == 0.1
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", *GAINS, "--runs", "1",
                       "--duration", "1", "--tolerance", "1", "--jobs", "1",
                       "--no-certificate", "--no-bound")
    assert ("sampling: tau_m = 0.01 s (example thesis-fig-2.3), tau_M = 0.1 s "
            "(example thesis-fig-2.3)") in out


def test_graph_file_needs_tau_M_and_defaults_tau_m_to_zero(capsys, tmp_path):
    path = tmp_path / "g.json"
    path.write_text(example_text("thesis-fig-2.3"))
    code, _, err = run(capsys, "validate", str(path), *GAINS, "--runs", "1")
    assert code == 2 and "--tau-M is required" in err
    code, out, err = run(capsys, "validate", str(path), *GAINS, "--tau-M", "0.1", "--runs",
                         "1", "--duration", "1", "--tolerance", "1", "--jobs", "1",
                         "--no-certificate", "--no-bound", "--json")
    assert code == 0, err
    assert json.loads(out)["sampling"]["tau_m"] == 0.0
    assert json.loads(out)["sampling"]["tau_m_source"] == "default"


# -- item 5: reproducible JSON ---------------------------------------------------------------

def test_seeded_json_is_byte_identical_across_runs_and_jobs(capsys):
    argv = [*GAINS, *SAMPLING, *SHORT, "--seed", "7", "--json"]
    first = subprocess.run([*COMMAND, *argv, "--jobs", "2"], capture_output=True, timeout=120)
    second = subprocess.run([*COMMAND, *argv, "--jobs", "2"], capture_output=True, timeout=120)
    assert first.returncode == second.returncode == 0, first.stderr
    assert first.stdout == second.stdout
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", *argv, "--jobs", "1")
    assert code == 0 and out.encode() == first.stdout
    d = json.loads(out)
    assert "seconds" not in d and "jobs" not in d
    assert "solve_seconds" not in d["certificate"]


# -- item 6: no NaN --------------------------------------------------------------------------

def test_no_decay_estimate_is_null_with_a_note(capsys, fig23):
    report = validate(fig23, Gains(13, 1.2, 1.0), 0.1, 0.01, runs=2, duration=0.05,
                      output_dt=0.05, jobs=1)
    assert report.worst_decay_rate is None and report.median_decay_rate is None
    assert "no run has a decay-rate estimate" in report.decay_rate_note
    dumps_json(report.as_dict())  # raises on NaN
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", *GAINS, "--runs", "2",
                         "--duration", "0.05", "--output-dt", "0.05", "--jobs", "1", "--json")
    assert code == 3, err  # the runs do not converge in 0.05 s
    d = json.loads(out)  # parses: no NaN
    assert d["worst_decay_rate"] is None and d["median_decay_rate"] is None
    assert "decay_rate_note" in d and d["certificate"]["decay_consistent"] is None
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", *GAINS, "--runs", "2",
                       "--duration", "0.05", "--output-dt", "0.05", "--jobs", "1")
    assert "measured decay rate: none (no run has a decay-rate estimate" in out
    assert "nan" not in out
