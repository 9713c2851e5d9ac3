"""``extends:`` in scenario files (sim_validate.inheritance): variants state only what differs."""

import numpy as np
import pytest

from sim_validate.cli import main
from sim_validate.examples import load_example_scenario, scenario_names, scenario_text
from sim_validate.exceptions import ScenarioError
from sim_validate.inheritance import MAX_DEPTH, merge
from sim_validate.scenario import load_scenario
from synth.graph import parse_text

#: The §3.3.3 initial states (the thesis's section 3.3.3), written out here as an independent
#: copy to check that every square and circle variant inherits them.
SECTION_333_R = [[-8, -5.5], [-6, 0], [-4.5, 5], [-6, 8]]


def _raw(name):
    return parse_text(scenario_text(name), f"{name}.yaml")


def _variants():
    return [n for n in scenario_names() if "extends" in _raw(n)]


def test_the_thesis_variants_extend_their_base_scenario():
    # measured: 16 of the 20 embedded scenarios are variants (2.10, 2.12, 2.14, 2.19, 3.6-3.14
    # and seven of the eight square/circle files)
    assert len(_variants()) == 16
    assert "extends" not in _raw("thesis-fig-3.20-square-static")


@pytest.mark.parametrize("name", ["thesis-fig-3.24-square-input-no-repulsion",
                                  "thesis-fig-3.28-circle-input-no-repulsion"])
def test_a_two_level_variant_gets_every_datum_from_its_chain(name):
    sc = load_example_scenario(name)
    assert sc.collision.R == 2.0 and sc.collision.r == 0.25 and not sc.collision.repulsion
    assert np.array_equal(sc.r_init, SECTION_333_R)
    assert sc.gains.theta == 10 and sc.gains.lam == 0.6 and sc.tau_M == 0.2
    assert sc.leader_input.kind == "constant"
    assert sc.name == name and sc.thesis["section"] == "3.3.3"


def test_the_radii_and_initial_states_of_section_333_are_in_one_file():
    holders = [n for n in scenario_names() if "collision" in _raw(n) and "R" in
               _raw(n)["collision"]]
    assert holders == ["thesis-fig-3.20-square-static"]
    assert [n for n in scenario_names() if _raw(n).get("initial", {}).get("r") ==
            SECTION_333_R] == ["thesis-fig-3.20-square-static"]


@pytest.mark.parametrize("name", _variants())
def test_a_variant_repeats_nothing_of_its_parent(name):
    data = _raw(name)
    parent = _raw(data["extends"])

    def repeated(child, base, path):
        for key, value in child.items():
            if key in ("name", "thesis", "extends"):
                continue
            if isinstance(value, dict) and isinstance(base.get(key), dict) and \
                    "kind" not in value:
                yield from repeated(value, base[key], f"{path}{key}.")
            elif key in base and base[key] == value:
                yield f"{path}{key}"

    assert list(repeated(data, parent, "")) == []


def test_merge_replaces_a_mapping_with_a_kind_whole():
    assert merge({"leader": {"r0": [0], "input": {"kind": "constant", "value": [1]}}},
                 {"leader": {"input": {"kind": "zero"}}}) == \
        {"leader": {"r0": [0], "input": {"kind": "zero"}}}
    assert merge({"a": [1, 2]}, {"a": [3]}) == {"a": [3]}


def test_a_file_extends_an_embedded_scenario_and_overrides_one_key(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("extends: thesis-fig-2.8\ngains: {theta: 15}\n")
    sc = load_scenario(path)
    base = load_example_scenario("thesis-fig-2.8")
    assert sc.name == "mine"           # the parent's name is not inherited
    assert sc.thesis == {}             # nor its thesis provenance
    assert (sc.gains.theta, sc.gains.lam, sc.gains.cbar) == (15, 1.2, 1)
    assert sc.duration == base.duration and sc.seed == base.seed
    assert np.array_equal(sc.r_init, base.r_init)


def test_a_parent_file_keeps_its_relative_graph_file(tmp_path):
    (tmp_path / "base").mkdir()
    (tmp_path / "base" / "g.yaml").write_text(
        "name: line\nfollowers: 2\nedges: [[1, 2]]\nleader: [1]\n")
    (tmp_path / "base" / "parent.yaml").write_text(
        "graph: g.yaml\ngains: {theta: 10, lambda: 1, cbar: 1}\n"
        "sampling: {tau_m: 0.01, tau_M: 0.1}\nduration: 5\n")
    child = tmp_path / "child.yaml"
    child.write_text("extends: base/parent.yaml\nduration: 2\n")
    sc = load_scenario(child)
    assert sc.N == 2 and sc.duration == 2 and sc.tau_M == 0.1


def test_a_cycle_is_refused_naming_its_files(tmp_path, capsys):
    (tmp_path / "a.yaml").write_text("extends: b.yaml\n")
    (tmp_path / "b.yaml").write_text("extends: a.yaml\n")
    with pytest.raises(ScenarioError, match=r"cycle: .*b\.yaml -> .*a\.yaml -> .*b\.yaml"):
        load_scenario(tmp_path / "a.yaml")
    assert main(["run", str(tmp_path / "a.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "makes a cycle" in err and "a.yaml" in err


def test_a_chain_longer_than_the_limit_is_refused(tmp_path):
    for k in range(MAX_DEPTH + 2):
        (tmp_path / f"s{k}.yaml").write_text(f"extends: s{k + 1}.yaml\n")
    (tmp_path / f"s{MAX_DEPTH + 2}.yaml").write_text("extends: thesis-fig-2.8\n")
    with pytest.raises(ScenarioError, match=f"chain longer than {MAX_DEPTH}"):
        load_scenario(tmp_path / "s0.yaml")


@pytest.mark.parametrize("text, message", [
    ("extends: no-such-scenario\n", "'no-such-scenario' is neither an embedded scenario"),
    ("extends: [thesis-fig-2.8]\n", "'extends' must name a scenario"),
    ("extends: ''\n", "'extends' must name a scenario"),
])
def test_a_bad_extends_is_one_line_naming_it(tmp_path, text, message):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_a_parent_that_is_not_a_mapping_is_refused(tmp_path):
    (tmp_path / "p.yaml").write_text("[1, 2]\n")
    (tmp_path / "s.yaml").write_text("extends: p.yaml\n")
    with pytest.raises(ScenarioError, match="p.yaml is not a scenario"):
        load_scenario(tmp_path / "s.yaml")
