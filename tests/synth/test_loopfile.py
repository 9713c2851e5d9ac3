"""Any sampled-data loop from a file: ``synth certify --loop`` and ``synth attack --loop``.

Reference values: the standard benchmark (A = [[0, 1], [0, -0.1]], B = [0, 0.1]^T,
K = -[3.75, 11.5]; exact periodic limit 1.7294 s) certified by each method as in
benchmarks/bench_certify.py (jensen 0.869 as published by Fridman et al. 2004; wirtinger
1.365, looped 1.532, clock 1.654 at 32 segments; lifted at least 1.7285), to 1 %: each is a
bisection endpoint to 0.1 % and another BLAS can move a borderline verdict by a step.
"""

import json

import numpy as np
import pytest
import scipy.linalg
from cli_runner import run_cli

from synth.attack import attack
from synth.cli import main
from synth.loopfile import parse_loop

BENCH = "A: [[0, 1], [0, -0.1]]\nB: [[0], [0.1]]\nK: [[-3.75, -11.5]]\ntau_M: 1.0\n"
#: A + BK has eigenvalues 0.25 ± 0.97i, yet periodic sampling with h near 2.7 s is stable
#: (spectral radius 0.09 at 2.7 s, 0.19 at 2.6 s, 0.24 at 2.8 s).
UNSTABLE = "A: [[0, -1], [1.5, -1]]\nB: [[0], [1]]\nK: [[-0.5, 1.5]]\n"


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


def _write(tmp_path, text, name="loop.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_benchmark_through_the_loop_file(capsys, tmp_path):
    code, out, _ = run(capsys, "certify", "--loop", _write(tmp_path, BENCH), "--max-tau-M",
                       "--json")
    assert code == 0
    d = json.loads(out)
    best = {r["method"]: r["tau_M_max"] for r in d["methods"]}
    for method, expected in (("jensen", 0.869), ("wirtinger", 1.365), ("looped", 1.532),
                             ("clock", 1.654)):
        assert best[method] == pytest.approx(expected, rel=1e-2), method
    assert best["lifted"] >= 1.7285  # the target (tests/synth/test_lifted.py)
    assert all(value < 1.7294 for value in best.values())  # never beyond the exact limit


def test_attack_finds_the_exact_periodic_limit(tmp_path, capsys):
    code, out, _ = run(capsys, "attack", "--loop", _write(tmp_path, BENCH), "--tau-M", "1.8",
                       "--min-tau", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["destabilising"] and d["min_tau"] == pytest.approx(1.7294, rel=1e-3)


def _periodic_radius(loop, h):
    n = loop.A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:] = loop.A, loop.B @ loop.K
    E = scipy.linalg.expm(M * h)
    return max(abs(np.linalg.eigvals(E[:n, :n] + E[:n, n:])))


def test_unstable_continuous_loop_needs_an_interval(capsys, tmp_path):
    path = _write(tmp_path, UNSTABLE)
    code, out, _ = run(capsys, "certify", "--loop", path, "--tau-M", "2.8", "--json")
    assert code == 3
    rows = json.loads(out)["methods"]
    assert not any(r["applies"] for r in rows)
    assert "tau_m > 0" in rows[-1]["reason"] and "not Hurwitz" in rows[0]["reason"]
    assert "lifted" in rows[0]["reason"]
    code, out, _ = run(capsys, "certify", "--loop", path, "--tau-m", "2.6", "--tau-M", "2.8",
                       "--json")
    assert code == 0
    rows = {r["method"]: r for r in json.loads(out)["methods"]}
    assert rows["clock"]["certified"] and not rows["wirtinger"]["applies"]
    loop = parse_loop(json.loads(json.dumps(
        {"A": [[0, -1], [1.5, -1]], "B": [[0], [1]], "K": [[-0.5, 1.5]]})))
    # the certified interval: periodic sampling stable across it, and no attack grows
    assert all(_periodic_radius(loop, h) < 1 for h in np.linspace(2.6, 2.8, 9))
    assert attack(loop.system, 2.8, 2.6).growth_rate < 0


def test_several_clocks():
    loop = parse_loop({"A": [[0, 1], [-1, -1]], "B": [[1, 0], [0, 1]],
                       "K": [[-1, 0], [0, -2]], "clocks": {1: 1, 2: 2}})
    s = loop.system
    Acl = loop.A + loop.B @ loop.K
    np.testing.assert_array_equal(s.A, Acl)
    np.testing.assert_array_equal(s.E, -loop.K @ Acl)
    np.testing.assert_array_equal(s.F, -loop.K @ loop.B)
    assert [list(c) for c in s.clocks] == [[0], [1]] and loop.clocks == 2
    one = parse_loop({"A": [[0, 1], [-1, -1]], "B": [[1, 0], [0, 1]],
                      "K": [[-1, 0], [0, -2]], "clocks": [1, 1]})
    assert one.clocks == 1 and one.system.p == 2  # one clock: the x-form of zoh_loop
    # two clocks can only be attacked harder than one: the synchronous schedules are a subset
    g2 = attack(s, 1.0, 0.0, families=("periodic", "cyclic", "phased")).growth_rate
    g1 = attack(one.system, 1.0, 0.0, families=("periodic", "cyclic")).growth_rate
    assert g2 >= g1 - 1e-9


@pytest.mark.parametrize("text, message", [
    ("A: [[0, 1]]\nB: [[0]]\nK: [[1, 1]]\n", "A must be square"),
    ("A: [[0, 1], [0, 0]]\nB: [[0], [1], [2]]\nK: [[1, 1]]\n", "B has 3 rows"),
    ("A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nK: [[1, 1, 1]]\n", "K must be 1 x 2"),
    ("A: [[0, .nan], [0, 0]]\nB: [[0], [1]]\nK: [[1, 1]]\n", "'A' entry (1, 2) is not finite"),
    ("A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nK: [[1, 1]]\nclocks: {3: 1}\n",
     "names channel 3, but B has 1 input"),
    ("B: [[0], [1]]\nK: [[1, 1]]\n", "missing 'A'"),
    ("A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nK: [[1, 1]]\ntau_m: 2\ntau_M: 1\n", "tau_m"),
    ("A: [[0, 1], [0, 0]]\nB: [[0], [1]]\nK: [[1, 1]]\n", "no tau_M in the file"),
])
def test_bad_loop_files(capsys, tmp_path, text, message):
    path = _write(tmp_path, text)
    code, _, err = run(capsys, "certify", "--loop", path)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("argv, message", [
    (["certify", "thesis-fig-2.3"], "--loop takes no GRAPH"),
    (["certify", "--method", "spectral"], "certifies networks, not a loop"),
    (["attack", "--schedule", "x.csv"], "a loop file has none"),
])
def test_bad_loop_options(capsys, tmp_path, argv, message):
    path = _write(tmp_path, BENCH)
    code, _, err = run(capsys, argv[0], "--loop", path, *argv[1:])
    assert code == 2 and message in err


def test_graph_commands_still_need_gains(capsys):
    code, _, err = run(capsys, "certify", "thesis-fig-2.3", "--theta", "13")
    assert code == 2 and "--lambda, --cbar" in err
    code, _, err = run(capsys, "attack", "--theta", "13", "--lambda", "1", "--cbar", "1")
    assert code == 2 and "give a GRAPH" in err


def test_clock_method_refuses_a_network(capsys):
    code, _, err = run(capsys, "certify", "thesis-fig-2.3", "--theta", "13", "--lambda", "1.2",
                       "--cbar", "1", "--method", "clock")
    assert code == 2 and "--loop" in err
