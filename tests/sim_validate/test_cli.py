"""The ``sim-validate`` command line."""

import csv
import json

import numpy as np
import pytest
from cli_runner import run_cli

from sim_validate.cli import main
from sim_validate.examples import load_example_scenario
from sim_validate.simulate import simulate


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


@pytest.fixture(scope="module")
def short_scenario(tmp_path_factory):
    path = tmp_path_factory.mktemp("sc") / "short.yaml"
    path.write_text(
        "name: short\ngraph: thesis-fig-2.3\ngains: {theta: 13, lambda: 1.2, cbar: 1}\n"
        "sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}\n"
        "leader: {r0: [0], v0: [5], input: {kind: sinusoid, amplitude: 0.0625, "
        "frequency: 0.25}}\ninitial: {seed: 3}\nduration: 2\noutput_dt: 0.05\n")
    return path


def test_run_json_trajectory_and_plots(capsys, tmp_path, short_scenario):
    traj = tmp_path / "traj.csv"
    code, out, err = run(capsys, "run", str(short_scenario), "--out", str(tmp_path / "o"),
                         "--json", "--trajectory", str(traj))
    assert code == 0, err
    s = json.loads(out)
    for key in ("final_tracking_error", "max_tracking_error", "final_estimation_error",
                "decay_rate", "diverged", "bound_2_23", "samples"):
        assert key in s
    assert s["diverged"] is False and s["bound_2_23"]["applies"] is False
    assert (tmp_path / "o" / "summary.json").exists()
    for name in ("positions.png", "velocities.png", "tracking_errors.png",
                 "estimation_errors.png", "sampling.png"):
        assert (tmp_path / "o" / name).stat().st_size > 1000, name
    with open(traj, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", "agent", "r1", "v1"]
    assert len(rows) == 1 + 41 * 11  # 41 output instants (0..2 s by 0.05) x (leader + 10)
    # the CSV holds the simulated numbers exactly (repr round trip)
    res = simulate(load_example_scenario("thesis-fig-2.12").with_changes(
        duration=2.0, output_dt=0.05, leader_v0=[5.0]))
    last = [r for r in rows[1:] if r[0] == repr(2.0)]
    assert [float(r[2]) for r in last] == res.r[-1, :, 0].tolist()


def test_run_embedded_human_summary(capsys, tmp_path):
    code, out, _ = run(capsys, "run", "thesis-fig-2.18", "--out", str(tmp_path), "--no-plots",
                       "--seed", "4")
    assert code == 0
    assert "thesis-fig-2.18" in out and "switching topology" in out and "seed 4" in out


def test_run_reports_divergence(capsys, tmp_path, short_scenario):
    bad = tmp_path / "bad.yaml"
    bad.write_text(short_scenario.read_text().replace("theta: 13", "theta: 0.3")
                   .replace("duration: 2", "duration: 200"))
    code, out, _ = run(capsys, "run", str(bad), "--no-plots", "--out", str(tmp_path / "b"))
    assert code == 3 and "DIVERGED at t = " in out


def test_examples(capsys):
    code, out, _ = run(capsys, "examples")
    assert code == 0 and "thesis-fig-2.12" in out and "thesis-fig-3.14" in out
    code, out, _ = run(capsys, "examples", "thesis-fig-2.12")
    assert "sinusoid" in out


def test_validate_json(capsys):
    code, out, err = run(capsys, "validate", "thesis-fig-2.3", "--theta", "13", "--lambda",
                         "1.2", "--cbar", "1", "--tau-M", "0.1", "--tau-m", "0.01", "--runs",
                         "4", "--jobs", "2", "--json")
    assert code == 0, err
    d = json.loads(out)
    # which certificate a field refers to (issue 10): outside Theorem 24's region, certified
    # by the sampled-data engine
    assert d["runs"] == 4 and d["passed"] == 4
    assert d["theorem24_region"]["inside"] is False and d["certificate"]["certified"] is True
    assert np.isfinite(d["worst_final_error"]) and d["worst_decay_rate"] > 0


def test_validate_failing_gains_exit_3(capsys):
    code, out, _ = run(capsys, "validate", "thesis-fig-2.3", "--theta", "0.3", "--lambda",
                       "1.2", "--cbar", "1", "--tau-M", "0.1", "--runs", "2", "--duration",
                       "60", "--jobs", "1", "--no-bound")
    assert code == 3 and "0/2 runs passed" in out


@pytest.mark.parametrize("argv, message", [
    (["run", "nope.yaml"], "nope.yaml: no such file"),
    (["run", "not-a-scenario"], "neither a scenario file nor an embedded scenario"),
    (["validate", "thesis-fig-2.3", "--theta", "-1", "--lambda", "1", "--cbar", "1",
      "--tau-M", "0.1"], "argument --theta: must be > 0"),
    (["validate", "thesis-fig-2.3", "--theta", "1", "--lambda", "1", "--cbar", "1",
      "--tau-M", "0.1", "--tau-m", "0.2"], "tau_m must be in [0, tau_M)"),
    (["validate", "thesis-fig-2.16-g1", "thesis-fig-2.3", "--theta", "1", "--lambda", "1",
      "--cbar", "1", "--tau-M", "0.1"], "every graph of a switching set has the same followers"),
    (["validate", "thesis-fig-2.16", "--theta", "10", "--lambda", "0.7", "--cbar", "1.6",
      "--chatter", "0"], "argument --chatter: must be >= 1"),
    (["examples", "nope"], "unknown scenario 'nope'"),
])
def test_bad_input(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2, err
    assert message in err and err.count("\n") == 1


def test_bad_schedule_file(capsys, tmp_path, short_scenario):
    (tmp_path / "rec.csv").write_text("receiver,sender,time\n1,2,0\n1,2,abc\n")
    sc = tmp_path / "s.yaml"
    sc.write_text(short_scenario.read_text().replace("seed: 1}", "schedule: rec.csv}"))
    code, _, err = run(capsys, "run", str(sc), "--no-plots", "--out", str(tmp_path / "x"))
    assert code == 2 and "rec.csv" in err and "line 3" in err
