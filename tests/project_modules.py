"""The modules of the three packages, read from the source tree.

Shared by the tests that walk every module's source (imports, doctests, exceptions, API pages),
so that they all see the same modules under the same names.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The packages, lowest layer first: each may import only the ones before it.
PACKAGES = ("synth", "sim_validate", "proofs_check")


def module_paths():
    """``{dotted module name: source path}`` of every module, sorted by path; a package is
    named by its folder (its ``__init__.py``)."""
    found = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    return found
