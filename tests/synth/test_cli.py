"""The ``synth`` command line: human and JSON output, examples, and every bad input."""

import json
import re

import pytest
from cli_runner import run_cli

from synth import omega as omega_module
from synth.cli import main

JSON_KEYS = {"omega", "rho", "omega_max", "omega_min", "h_max", "P", "Q", "K_o", "K_c",
             "constants", "epsilon_star", "varrho", "varrho_bar", "bounds", "gains",
             "guarantees", "formulas"}
CONSTANT_KEYS = {"k1", "k2", "k3", "k4", "k5", "k6", "k2_bar", "k3_bar", "k4_bar", "k5_bar",
                 "k6_bar", "l1", "l2"}


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


def test_json_keys(default_json, fig23_result):
    d = default_json
    assert JSON_KEYS <= set(d)
    assert set(d["constants"]) == CONSTANT_KEYS
    assert set(d["bounds"]) == {"theta_max", "lambda_max", "cbar_min"}
    assert set(d["gains"]) == {"theta", "lambda", "cbar"}
    assert set(d["guarantees"]) == {"decay_rate", "ultimate_bound"}
    assert d["formulas"] == "corrected"  # the verified corrections are the default
    names = {x["name"] for x in d["formula_differences"]}
    assert {"beta", "ultimate_bound", "lemma16_c", "lemma16_k"} <= names
    assert d["P"] == [[1, -1], [-1, 2]] and d["Q"] == [[1, 1], [1, 2]]
    assert d["K_o"] == [[2], [1]] and d["K_c"] == [[1, 2]]
    assert len(d["omega"]) == 10 and d["tau_M"] == 0.1 and d["tau_m"] == 0.01
    # the same numbers as the library (the CLI is a thin layer); delta0 differs (0 here)
    for k in ("theta_max", "lambda_max", "cbar_min"):
        assert d["bounds"][k] == pytest.approx(fig23_result.bounds[k], rel=1e-6)
    assert d["guarantees"]["ultimate_bound"] == 0.0
    assert d["graph"] == {"name": "thesis-fig-2.3", "followers": 10, "edges": 12,
                          "pinned": [2, 5], "spanning_tree": True, "weighted": False}


def test_human_report(capsys):
    code, out, err = run(capsys, "gains", "--delta0", "0.0625")
    assert code == 0 and err == ""
    for text in ("Theorem 24", "thesis-fig-2.3: 10 followers, 12 edges, leader -> followers 2, 5",
                 "Assumption 19): yes", "Lemma 18): yes", "P   (A.2) = [[1, -1], [-1, 2]]",
                 "Q   (A.3) = [[1, 1], [1, 2]]", "k1      (A.13)", "epsilon*", "varrho_bar",
                 "Admissible region", "Recommended gains", "decay rate", "ultimate bound",
                 "outside (theta/theta_max"):
        assert text in out, text


def test_human_report_numbers_match_json(capsys, default_json):
    _, out, _ = run(capsys, "gains")
    theta_max = default_json["bounds"]["theta_max"]
    assert f"theta_max = varrho_bar/tau_M = {theta_max:.6g}" in out


def test_switching_set_json(capsys):
    code, out, _ = run(capsys, "gains", "thesis-fig-2.16", "--json", "--omega-method", "lmi",
                       "--analytic-only")
    assert code == 0
    d = json.loads(out)
    assert JSON_KEYS <= set(d)
    assert {"per_graph", "beta_bar", "K", "adt_threshold"} <= set(d["switching"])
    assert [g["name"] for g in d["switching"]["per_graph"]] == [
        "thesis-fig-2.16-g1", "thesis-fig-2.16-g2", "thesis-fig-2.16-g3"]
    assert d["tau_M"] == 0.2


def test_switching_set_human(capsys, monkeypatch):
    """Two graphs of the set: the certified threshold (synth.switched) beside Theorem 29's.

    The certificate is asked for at α = 0.25 1/s only (9 LMI solves, not the 30 of the α
    search, which tests/synth/test_switched.py runs on a small pair): this test is about what
    ``synth gains`` reports, and the threshold printed is a verified one either way."""
    import synth.switched

    full = synth.switched.certify_switching
    asked = []

    def at_one_rate(networks, *args, **kwargs):
        asked.append(kwargs.get("alpha"))
        return full(networks, *args, alpha=0.25, **kwargs)

    monkeypatch.setattr(synth.switched, "certify_switching", at_one_rate)
    code, out, _ = run(capsys, "gains", "thesis-fig-2.16-g1", "thesis-fig-2.16-g2",
                       "--omega-method", "lmi")
    assert code == 0 and asked == [None]
    assert "Theorem 29 (switching set of 2 graphs)" in out and "(2.34)" in out
    head = out.splitlines()[0]
    certified = float(re.search(r"tau_a\* = ([0-9.e+-]+) s", head).group(1))
    theorem = float(re.search(r"at its own gains: ([0-9.e+-]+) s", head).group(1))
    # measured: 3.8 s against 9.3e8 s; the certified value is re-verified, Theorem 29's is
    # the corrected formula (2.34) at its own (tiny) gains
    assert 0 < certified < 10 and theorem > 1e8


def test_graph_file_and_dimension(capsys, tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text("name: line\nfollowers: 3\nedges: [[1, 2], [2, 3]]\nleader: [1]\n")
    code, out, _ = run(capsys, "gains", str(path), "--tau-M", "0.05", "--dimension", "2",
                       "--json")
    assert code == 0
    d = json.loads(out)
    assert d["graph"]["name"] == "line" and d["dimension"] == 2 and d["tau_M"] == 0.05


def test_examples_list_and_show(capsys):
    code, out, _ = run(capsys, "examples")
    assert code == 0 and "thesis-fig-2.3" in out and "set thesis-fig-2.16" in out
    code, out, _ = run(capsys, "examples", "thesis-fig-2.3")
    assert code == 0 and json.loads(out)["leader"] == [2, 5]
    code, out, _ = run(capsys, "examples", "--json")
    names = {e["name"] for e in json.loads(out)["examples"]}
    assert {"thesis-fig-2.3", "thesis-fig-3.2", "thesis-fig-3.18"} <= names


BAD_FILES = [
    ("unk.json", '{"followers": 3, "edges": [[1,2],[2,3]], "leader": [1], "foo": 1}',
     "unknown key 'foo'"),
    ("bad.json", '{"followers": 3,\n "edges": [[1,2]],}', "invalid JSON at line 2, column 19"),
    ("bad.yaml", "followers: 3\nedges: [[1,2]\nleader: [1]\n", "invalid YAML at line 3"),
    ("range.json", '{"followers": 3, "edges": [[1,2],[2,4]], "leader": [1]}',
     r"edge #2 [2, 4] names follower 4 outside 1..3"),
    ("loop.json", '{"followers": 3, "edges": [[1,1]], "leader": [1]}', "is a self-loop"),
    ("dup.json", '{"followers": 3, "edges": [[1,2],[1,2]], "leader": [1]}', "duplicates edge #1"),
    ("w.json", '{"followers": 2, "edges": [[1,2]], "leader": [1], "weights": [0]}',
     "must be > 0, got 0"),
    ("nsq.json", '{"adjacency": [[0,1],[0]], "pinning": [1,0]}', "adjacency is not square"),
    ("nn.json", '{"adjacency": [[0,"a"],[0,0]], "pinning": [1,0]}', "is not a number"),
    ("pin.json", '{"adjacency": [[0,0],[1,0]], "pinning": [1]}', "'pinning' has 1 entries"),
    ("nopin.json", '{"followers": 2, "edges": [[1,2]], "leader": []}', "no follower is pinned"),
    ("tree.json", '{"followers": 4, "edges": [[1,2],[3,4]], "leader": [1]}',
     "the leader cannot reach followers 3, 4"),
]


@pytest.mark.parametrize("name, content, message", BAD_FILES)
def test_bad_graph_files(capsys, tmp_path, name, content, message):
    path = tmp_path / name
    path.write_text(content)
    code, out, err = run(capsys, "gains", str(path), "--tau-M", "0.1")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err and name in err


@pytest.mark.parametrize("argv, message", [
    (["gains", "missing.json", "--tau-M", "0.1"], "missing.json: no such file"),
    (["gains", "no-such-example"], "neither a graph file nor an embedded example"),
    (["gains", "--tau-M", "0"], "tau_M must be > 0"),
    (["gains", "--tau-M", "-0.1"], "tau_M must be > 0"),
    (["gains", "--tau-M", "inf"], "argument --tau-M: not a finite number"),
    (["gains", "--tau-M", "abc"], "argument --tau-M: not a number"),
    (["gains", "--tau-m", "-1"], "tau_m must be >= 0"),
    (["gains", "--tau-m", "0.5"], "tau_m must be < tau_M"),
    (["gains", "--delta0", "-2"], "delta0 must be >= 0"),
    (["gains", "--delta0", "nan"], "argument --delta0: not a finite number"),
    (["gains", "--dimension", "0"], "argument --dimension: must be >= 1"),
    (["gains", "--formulas", "nope"], "argument --formulas: invalid choice"),
    (["gains", "thesis-sec-4.7"], "gives no tau_M for example 'thesis-sec-4.7'"),
    (["gains", "thesis-fig-2.3", "thesis-fig-2.16-g1", "--tau-M", "0.1"], "same followers"),
    (["examples", "nope"], "unknown example 'nope'"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_arguments(capsys, argv, message):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2, err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_solver_failure_exit_code(capsys, monkeypatch):
    import cvxpy as cp

    monkeypatch.setattr(omega_module, "_solve", lambda problem, what: cp.OPTIMAL_INACCURATE)
    code, out, err = run(capsys, "gains", "--omega-method", "lmi")
    assert code == 3 and out == ""
    assert "status 'optimal_inaccurate'" in err and err.count("\n") == 1


def test_internal_error_is_one_line(capsys, monkeypatch):
    import synth.theorem24 as t24

    def broken(*args, **kwargs):
        raise ZeroDivisionError("simulated bug")

    monkeypatch.setattr(t24, "theorem24", broken)
    monkeypatch.delenv("SYNTH_DEBUG", raising=False)
    code, out, err = run(capsys, "gains")
    assert code == 1 and "internal error: ZeroDivisionError: simulated bug" in err
    assert err.count("\n") == 1
