"""``synth certify --formation``: the certificate of the formation error (Theorem 36, Appendix C)
is that of the consensus loop, for constant and rotating formations; bad formation input."""

import json
import re
from pathlib import Path

import pytest
from cli_runner import run_cli

from synth.cli import main
from synth.exceptions import InputError
from synth.formation import parse_formation

SCENARIOS = Path(__file__).resolve().parents[2] / "sim_validate" / "data" / "scenarios"
FIG_3_10 = SCENARIOS / "thesis-fig-3.10.yaml"   # graph thesis-fig-3.2, rotating formation
CERTIFY = ["certify", "thesis-fig-3.2", "--theta", "11", "--lambda", "1", "--cbar", "1",
           "--tau-M", "0.13", "--decay", "--json", "--quiet"]


def test_formation_certificate_is_the_consensus_certificate(capsys):
    """With the rotating formation of Fig. 3.10 the report names the formation and carries the
    very numbers of the consensus loop (the same loop: the same computation, bit for bit)."""
    code, out, _ = run_cli(main, capsys, *CERTIFY, "--formation", FIG_3_10)
    assert code == 0
    with_formation = json.loads(out)
    code, out, _ = run_cli(main, capsys, *CERTIFY)
    plain = json.loads(out)
    assert with_formation["formation"] == "circular, radius 10, rate 0.1 rad/s"
    assert "formation" not in plain
    for key in ("certified", "margin", "decay_rate", "components"):
        assert with_formation[key] == plain[key]
    assert plain["certified"] and plain["decay_rate"] > 0


def test_text_report_states_the_reduction(capsys):
    code, out, _ = run_cli(main, capsys, *[a for a in CERTIFY if a != "--json"],
                           "--formation", FIG_3_10)
    assert code == 0 and "formation (circular, radius 10, rate 0.1 rad/s)" in out
    assert "Appendix C" in out and "E-C.2" in out


@pytest.mark.parametrize("content, match", [
    ("formation: {kind: constant, offsets: [[1, 2], [3, 4]]}", r"formation.offsets must be 6"),
    ("formation: {kind: spiral}", r"unknown kind 'spiral'"),
    ("formation: {kind: circular, radius: -1}", r"formation.radius must be > 0"),
    ("formation: {kind: circular, phases: [0, 1]}", r"one phase per follower \(6\)"),
    ("graph: thesis-fig-3.2", r"no 'formation' section"),
])
def test_bad_formation_files_exit_2_with_one_line(tmp_path, capsys, content, match):
    path = tmp_path / "formation.yaml"
    path.write_text(content + "\n")
    code, out, err = run_cli(main, capsys, *CERTIFY, "--formation", path)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert str(path) in err
    assert re.search(match, err), err


def test_missing_formation_file(tmp_path, capsys):
    code, _, err = run_cli(main, capsys, *CERTIFY, "--formation", tmp_path / "none.yaml")
    assert code == 2 and "no such file" in err and err.count("\n") == 1


def test_parse_formation_accepts_the_schema_of_the_scenarios():
    assert parse_formation(None, 3).kind == "none"
    assert parse_formation({"kind": "constant", "offsets": [[0, 1]] * 3}, 3).kind == "constant"
    spec = parse_formation({"kind": "circular", "radius": 10, "rate": 0.1}, 6)
    assert spec.time_varying and spec.followers == 6
    with pytest.raises(InputError, match="mapping with a 'kind'"):
        parse_formation([1, 2], 3)


def test_synth_reads_every_scenario_formation_as_sim_validate_does():
    """synth.formation is a deliberate second reader of sim_validate's formation schema (synth
    may not import sim_validate): on every embedded scenario both give the same kind, and for
    the rotating ones the same radius and rate (sim_validate's defaults included)."""
    import yaml

    from sim_validate.scenario import load_scenario

    seen = set()
    for path in sorted(SCENARIOS.glob("*.yaml")):
        data = yaml.safe_load(path.read_text())
        if "formation" not in data:
            continue
        sim = load_scenario(path).formation
        mine = parse_formation(data["formation"], len(load_scenario(path).r_init))
        assert mine.kind == sim.kind, path.name
        if sim.kind == "circular":
            assert mine.description == (f"circular, radius {sim.params['radius']:g}, "
                                        f"rate {sim.params['rate']:g} rad/s")
        seen.add(sim.kind)
    assert {"constant", "circular"} <= seen
    for spec in ({"kind": "circular"}, {"kind": "circular", "radius": 3.0}):
        from sim_validate.scenario import _formation

        sim = _formation(spec, 4, 2, "")
        assert parse_formation(spec, 4).description == (
            f"circular, radius {sim.params['radius']:g}, rate {sim.params['rate']:g} rad/s")
