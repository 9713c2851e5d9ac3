"""The lint configuration of ``pyproject.toml`` holds on the whole project (``ruff check``).

It includes mccabe's complexity limit (C901, 10 branches): functions that do several things are
split so that each reads in one screen (issue 16).  A planted function with eleven branches
shows that the check can fail.
"""

import subprocess
import sys

from project_modules import PACKAGES, ROOT

FOLDERS = (*PACKAGES, "tests", "benchmarks", "docs")


def _ruff(*paths, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "ruff", "check", "--output-format", "concise",
                           *paths], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_the_project_passes_ruff():
    result = _ruff(*FOLDERS)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]


def test_a_planted_complex_function_fails(tmp_path):
    branches = "\n".join(f"    if x == {k}:\n        return {k}" for k in range(11))
    (tmp_path / "planted.py").write_text(f"def planted(x):\n{branches}\n    return -1\n")
    (tmp_path / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text())
    result = _ruff("planted.py", cwd=tmp_path)
    assert result.returncode == 1 and "C901 `planted` is too complex (12 > 10)" in result.stdout
