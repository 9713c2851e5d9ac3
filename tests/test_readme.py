"""The README matches the program (issue 10, items 2 and 5).

* Every ``console`` block is executed: a line ``$ CMD`` runs ``CMD`` with the installed console
  scripts, and the lines after it must appear in the output in order — consecutively, except
  where the README writes ``...`` (lines left out).  Text must be equal; numbers must agree to
  :data:`REL_TOL`.
* Every graph (``json`` block with ``edges`` or ``adjacency``) and scenario (``yaml`` block with
  ``graph:``) example in the README is accepted by the loaders.
* The ``--method`` choices each synopsis lists are the command line's.
"""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BIN = Path(sys.executable).parent
#: Relative tolerance on printed numbers.  The certified rates and intervals are bisection
#: endpoints (decay rate to 2 %, tau_M to 0.5 %); another BLAS can move a borderline verdict
#: by one bisection step, so 3 % covers a step of the coarsest bisection; Theorem 24's numbers
#: are closed forms of a verified Omega printed to 6 digits and agree far closer.
REL_TOL = 0.03
_NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def _console_commands():
    cases = []
    for block in _blocks("console"):
        command, expected = None, []
        for line in block.splitlines():
            if line.startswith("$ "):
                if command:
                    cases.append((command, expected))
                command, expected = line[2:], []
            else:
                expected.append(line)
        if command:
            cases.append((command, expected))
    return cases


def _same(expected, actual):
    if _NUMBER.sub("#", expected).rstrip() != _NUMBER.sub("#", actual).rstrip():
        return False
    for a, b in zip(_NUMBER.findall(expected), _NUMBER.findall(actual)):
        x, y = float(a), float(b)
        if abs(x - y) > REL_TOL * max(abs(x), abs(y)):
            return False
    return True


def _match(expected, actual):
    """Match README lines against the output; return None or the first line that fails."""
    pos, gap = 0, False
    for line in expected:
        if line.strip() == "...":
            gap = True
            continue
        if gap:
            while pos < len(actual) and not _same(line, actual[pos]):
                pos += 1
        if pos >= len(actual) or not _same(line, actual[pos]):
            return line
        pos, gap = pos + 1, False
    return None


CASES = _console_commands()


def test_readme_has_console_blocks():
    assert any(cmd.startswith("synth gains") for cmd, _ in CASES)


@pytest.mark.parametrize("command,expected", CASES, ids=[c for c, _ in CASES])
def test_console_block(command, expected, tmp_path):
    argv = shlex.split(command)
    argv[0] = str(BIN / argv[0])
    proc = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path, check=False,
                          timeout=900)
    assert proc.returncode == 0, proc.stderr
    failed = _match(expected, proc.stdout.splitlines())
    assert failed is None, f"README line not in the output of '{command}':\n{failed}"


def test_matcher_can_fail():
    assert _match(["a 1.00"], ["a 1.02"]) is None
    assert _match(["a 1.00"], ["a 1.05"]) == "a 1.00"
    assert _match(["x", "...", "z"], ["x", "y", "z"]) is None
    assert _match(["x", "z"], ["x", "y", "z"]) == "z"


def test_graph_examples_are_accepted():
    import json

    from synth.graph import parse_graph_dict
    from synth.theorem24 import check_network

    graphs = [json.loads(b) for b in _blocks("json")
              if '"edges"' in b or '"adjacency"' in b]
    assert len(graphs) >= 2
    for data in graphs:
        network = parse_graph_dict(data, source="README")
        check_network(network)  # Assumption 19 and Lemma 18


def test_scenario_examples_are_accepted(tmp_path):
    from sim_validate.scenario import load_scenario

    scenarios = [b for b in _blocks("yaml") if "graph:" in b]
    assert scenarios
    for k, text in enumerate(scenarios):
        assert "graph" in yaml.safe_load(text)
        path = tmp_path / f"scenario-{k}.yaml"
        path.write_text(text, encoding="utf-8")
        load_scenario(path)


@pytest.mark.parametrize("command", ["certify", "tune", "gains"])
def test_method_choices_match_the_cli(command):
    from synth.cli import get_parser

    sub = next(a for a in get_parser()._actions if a.dest == "command").choices[command]
    choices = next(a for a in sub._actions if a.dest == "method").choices
    synopsis = re.search(rf"synth {command} .*?(?:```|\n\n)", README, flags=re.S).group(0)
    listed = re.search(r"--method ([a-z|]+)", synopsis)
    assert listed is not None, f"README synopsis of synth {command} lists no --method"
    assert tuple(listed.group(1).split("|")) == tuple(choices)
