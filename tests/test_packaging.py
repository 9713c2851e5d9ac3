"""The wheel that ``pip install .`` (the README's main command) builds holds every module.

A package list in ``pyproject.toml`` that names only the top-level packages leaves the
subpackages (``synth/certify``, ``sim_validate/collision``, ...) out of a non-editable install,
which the editable install of the tests never notices.  This test builds the wheel as ``pip``
does (about 10 s), from a copy of the sources (setuptools leaves a ``build/`` folder behind, and
a stale one would put deleted modules into a later wheel), and compares its files with the
source tree.
"""

import shutil
import subprocess
import sys
import zipfile

from project_modules import PACKAGES, ROOT, module_paths

#: What the copy of the sources leaves out: environments, caches and earlier builds.
IGNORED = shutil.ignore_patterns(".git", ".venv", "build", "dist", "*.egg-info", "__pycache__",
                                 ".*_cache", ".hypothesis", "_build", "notebooks", "out")


def _wheel_files(tmp_path):
    source = tmp_path / "source"
    shutil.copytree(ROOT, source, ignore=IGNORED)
    command = [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir",
               str(tmp_path), str(source)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    (wheel,) = tmp_path.glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        return {name for name in archive.namelist() if name.split("/")[0] in PACKAGES}


def _source_files():
    modules = {path.relative_to(ROOT).as_posix() for path in module_paths().values()}
    data = set()
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*"):
            if path.is_file() and path.suffix in (".json", ".yaml", ".typed"):
                data.add(path.relative_to(ROOT).as_posix())
    return modules, data


def test_the_wheel_holds_every_module_and_data_file(tmp_path):
    files = _wheel_files(tmp_path)
    modules, data = _source_files()
    assert {f"{package}/py.typed" for package in PACKAGES} <= data
    assert modules - files == set(), "modules missing from the wheel"
    assert data - files == set(), "data files missing from the wheel"
    assert {f for f in files if f.endswith(".py")} == modules
