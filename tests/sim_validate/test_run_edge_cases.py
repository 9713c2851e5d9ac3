"""Edge cases of ``sim-validate run`` (issue #10): output_dt longer than the duration, no NaN
or Infinity in any JSON, growth rate of a diverging run, the key at fault in a dimension
mismatch, packet-loss violations in the summary.

Each test is named after the bug it pins down and fails on the code before the fix.
"""

import json
import math
import re

import numpy as np
import pytest
import yaml
from cli_runner import run_cli

from sim_validate.cli import main
from sim_validate.exceptions import ScenarioError
from sim_validate.scenario import parse_scenario
from sim_validate.simulate import simulate

BASE = {"name": "edge", "graph": "thesis-fig-2.3", "gains": {"theta": 13, "lambda": 1.2,
                                                             "cbar": 1},
        "sampling": {"tau_m": 0.01, "tau_M": 0.1, "seed": 1},
        "leader": {"r0": [0], "v0": [5], "input": {"kind": "zero"}},
        "initial": {"seed": 3}, "duration": 2, "output_dt": 0.05}


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


def scenario_file(tmp_path, name="edge", **changes):
    data = {**BASE, **changes, "name": name}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def strict_json(text):
    """``json.loads`` that refuses NaN, Infinity and -Infinity."""
    def refuse(constant):
        raise ValueError(f"non-finite number {constant} in JSON")

    return json.loads(text, parse_constant=refuse)


# ------------------------------------------------------------------ 4. output_dt > duration
def test_output_dt_longer_than_duration_is_refused_in_the_scenario():
    """Regression: output_dt = 5 s with a 2 s run ran, printed decay rate nan."""
    with pytest.raises(ScenarioError, match=r"output_dt = 5\.0 s is longer than the duration = "
                                            r"2\.0 s"):
        parse_scenario({**BASE, "output_dt": 5.0}, source="bad.yaml")
    sc = parse_scenario(BASE, source="ok.yaml")
    with pytest.raises(ScenarioError, match="output_dt"):
        sc.with_changes(duration=0.01)
    assert sc.with_changes(duration=0.05).output_dt == 0.05  # equal is allowed


@pytest.mark.parametrize("how", ["file", "--duration"])
def test_output_dt_longer_than_duration_exit_2(capsys, tmp_path, how):
    if how == "file":
        argv = [scenario_file(tmp_path, output_dt=5.0)]
    else:
        argv = [scenario_file(tmp_path), "--duration", "0.01"]
    code, out, err = run(capsys, "run", *argv, "--no-plots", "--out", tmp_path / "o")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "output_dt" in err and "duration" in err
    if how == "--duration":
        assert "--duration 0.01" in err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ 5. no NaN in JSON
@pytest.mark.parametrize("scenario, duration", [
    ("thesis-fig-2.8", 2),
    ("thesis-fig-2.18", 2),          # switching topology
    ("thesis-fig-3.4", 2),           # formation
    ("thesis-fig-3.20-square-static", 1),   # collision avoidance (3.15)
    ("thesis-sec-4.10-triangle-static", 2),  # unicycle robots
])
def test_summary_json_has_no_nan_or_infinity(capsys, tmp_path, scenario, duration):
    out = tmp_path / "o"
    code, stdout, err = run(capsys, "run", scenario, "--duration", duration, "--no-plots",
                            "--out", out, "--json")
    assert code in (0, 3), err
    strict_json((out / "summary.json").read_text())  # NaN here before the fix (2.8, 3.4)
    strict_json(stdout)
    for name in ("manifest.json", "timing.json"):
        strict_json((out / name).read_text())


def test_undefined_decay_rate_is_null_with_a_reason(capsys, tmp_path):
    """Regression: three output instants gave decay rate NaN, written as NaN in summary.json."""
    path = scenario_file(tmp_path, duration=2, output_dt=1.0)
    code, stdout, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o")
    assert code == 0, err
    s = strict_json((tmp_path / "o" / "summary.json").read_text())
    assert s["decay_rate"] is None and s["growth_rate"] is None
    assert "fewer than 3 output instants" in s["decay_rate_reason"]
    assert "decay rate: undefined (fewer than 3 output instants" in stdout
    assert "nan" not in stdout.lower()


# ------------------------------------------------------------------ 6. diverging runs
def test_rates_of_closed_forms():
    """Growth and decay rates of exact exponentials (tolerance 1e-9)."""
    from sim_validate.result import estimate_rates

    t = np.linspace(0.0, 10.0, 201)
    grow = estimate_rates(t, 3.0 * np.exp(0.7 * t))
    assert grow.decay_rate is None and math.isclose(grow.growth_rate, 0.7, rel_tol=1e-9)
    decay = estimate_rates(t, 3.0 * np.exp(-0.7 * t))
    assert decay.growth_rate is None and math.isclose(decay.decay_rate, 0.7, rel_tol=1e-9)
    flat = estimate_rates(t, np.full_like(t, 2.0))
    assert flat.decay_rate is None and flat.growth_rate is None and "1/e" in flat.reason
    assert estimate_rates(t[:2], [1.0, 0.5]).reason.startswith("only 2")


DIVERGING = {"sampling": {"tau_m": 0.01, "tau_M": 0.5, "seed": 1}, "duration": 60}


def test_diverging_run_reports_a_growth_rate(capsys, tmp_path):
    """Regression: a run diverging to 1e10 printed "estimated decay rate 0 1/s"."""
    path = scenario_file(tmp_path, "diverging", **DIVERGING)
    code, stdout, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o")
    assert code == 3, err
    match = re.search(r"DIVERGED at t = ([0-9.]+) s \(growth rate ([0-9.]+) 1/s\)", stdout)
    assert match, stdout
    assert "decay rate 0 1/s" not in stdout and "estimated decay rate" not in stdout
    s = strict_json((tmp_path / "o" / "summary.json").read_text())
    assert s["diverged"] and s["decay_rate"] is None and "grows" in s["decay_rate_reason"]
    assert s["growth_rate"] == pytest.approx(float(match.group(2)), rel=1e-3)
    # the rate agrees with the error's growth from its smallest value to the divergence
    res = simulate(parse_scenario({**BASE, **DIVERGING}, source="diverging.yaml"))
    total = res.total_tracking_error()
    low = int(np.argmin(total))
    crude = math.log(total[-1] / total[low]) / (res.t[-1] - res.t[low])
    assert 0.5 * crude < s["growth_rate"] < 2.0 * crude
    assert float(match.group(1)) == pytest.approx(res.diverged_at, rel=1e-5)


def test_growing_run_that_has_not_diverged_yet(capsys, tmp_path):
    path = scenario_file(tmp_path, "growing", **{**DIVERGING, "duration": 8})
    code, stdout, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o",
                            "--json")
    s = strict_json(stdout)
    assert not s["diverged"] and s["decay_rate"] is None and s["growth_rate"] > 0
    code, stdout, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o")
    assert "the error GROWS: growth rate" in stdout


# ------------------------------------------------------------------ 7. dimension mismatch
def test_2d_leader_r0_in_a_1d_scenario_names_r0():
    """Regression: r0 = [0, 0] with a 1-D v0 was blamed on v0 ("leader.v0 must have 2")."""
    data = {**BASE, "leader": {"r0": [0, 0], "v0": [5]}}
    with pytest.raises(ScenarioError, match=r"leader\.r0 has 2 components but leader\.v0 has 1 "
                                            r"component") as info:
        parse_scenario(data, source="bad.yaml")
    assert "must have 2" not in str(info.value)
    rows = [[1.0]] * 10
    data["initial"] = {"r": rows, "v": rows}
    with pytest.raises(ScenarioError, match=r"bad\.yaml: leader\.r0 has 2 components, but "
                                            r"leader\.v0, initial\.r rows, initial\.v rows have "
                                            r"1 component"):
        parse_scenario(data, source="bad.yaml")


def test_dimension_mismatch_on_the_command_line(capsys, tmp_path):
    path = scenario_file(tmp_path, leader={"r0": [0, 0], "v0": [5]})
    code, _, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o")
    assert code == 2 and err.count("\n") == 1 and "leader.r0 has 2 components" in err


def test_explicit_dimension_blames_the_short_vector():
    data = {**BASE, "dimension": 2, "leader": {"r0": [0, 0], "v0": [5]}}
    with pytest.raises(ScenarioError, match=r"leader\.v0 must have 2 components, got 1"):
        parse_scenario(data, source="bad.yaml")


# ------------------------------------------------------------------ 8. packet loss
def test_packet_loss_violations_are_shown(capsys, tmp_path):
    """Regression: the README says the violations are shown; only their count was."""
    sampling = {"tau_m": 0.01, "tau_M": 0.1, "seed": 1, "packet_loss": 0.5}
    path = scenario_file(tmp_path, "lossy", sampling=sampling)
    code, stdout, err = run(capsys, "run", path, "--no-plots", "--out", tmp_path / "o")
    assert code == 0, err
    s = strict_json((tmp_path / "o" / "summary.json").read_text())
    res = simulate(parse_scenario({**BASE, "sampling": sampling}, source="lossy.yaml"))
    expected = sorted(res.packet_loss_violations, key=lambda v: (v[1], v[0]))[:5]
    assert s["packet_loss"] == 0.5 and s["packet_loss_violations"] == len(
        res.packet_loss_violations) > 5
    assert s["packet_loss_violations_first"] == [
        {"link": list(link), "t": start, "interval": end - start}
        for link, start, end in expected]
    assert all(v["interval"] >= 0.1 for v in s["packet_loss_violations_first"])
    count = s["packet_loss_violations"]
    assert f"packet loss p = 0.5: {count} intervals >= tau_M = 0.1 s without a sample" in stdout
    link, start, end = expected[0]
    assert (f"earliest: {link[0]}←{link[1]} at t = {start:.4g} s for {end - start:.4g} s"
            in stdout)
    assert f"(and {count - 5} more)" in stdout


def test_no_packet_loss_line_without_packet_loss(capsys, tmp_path):
    code, stdout, _ = run(capsys, "run", scenario_file(tmp_path), "--no-plots", "--out",
                          tmp_path / "o")
    assert code == 0 and "packet loss" not in stdout
    s = strict_json((tmp_path / "o" / "summary.json").read_text())
    assert s["packet_loss_violations"] == 0 and s["packet_loss_violations_first"] == []
