"""No JSON the project writes may contain NaN or Infinity (issue 10, item 5).

Two checks: every JSON the packages print or write goes through :mod:`synth.fileio`
(``allow_nan=False``), found by reading the source; and the serialiser refuses NaN and
infinity, so a non-finite value is an error to fix, never a file with ``NaN`` in it.
"""

import ast
import math
from pathlib import Path

import pytest

from synth.fileio import dumps_json, write_json

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("synth", "sim_validate", "proofs_check")


def _json_calls():
    """``(file, line)`` of every ``json.dump``/``json.dumps`` call outside synth/fileio.py."""
    found = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path == ROOT / "synth" / "fileio.py":
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                        and node.func.attr in ("dump", "dumps")
                        and isinstance(node.func.value, ast.Name)
                        and node.func.value.id == "json"):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return found


def test_every_json_goes_through_fileio():
    assert _json_calls() == []


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_values_are_refused(value, tmp_path):
    with pytest.raises(ValueError):
        dumps_json({"decay_rate": value})
    path = tmp_path / "summary.json"
    with pytest.raises(ValueError):
        write_json(path, {"nested": [1.0, {"x": value}]})
    assert list(tmp_path.iterdir()) == []  # nothing written, not even a temporary file


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    from synth.fileio import atomic_open

    path = tmp_path / "out.csv"
    path.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_open(path) as fh:
            fh.write("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == [
        "out.csv"]
    with atomic_open(path) as fh:
        fh.write("new\n")
    assert path.read_text() == "new\n"
