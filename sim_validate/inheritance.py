"""Scenario inheritance: ``extends:`` names a scenario whose keys a file starts from.

A variant of a scenario states only what differs::

    name: thesis-fig-3.26-circle-static-no-repulsion
    extends: thesis-fig-3.26-circle-static      # an embedded scenario, or a scenario file
    collision: {repulsion: false}               # R and r come from the parent

The parent's mapping is merged with the file's keys (:func:`merge`): a mapping is merged key by
key, at every depth, except one with a ``kind`` (a formation, a leader input), which replaces
the parent's whole because its other keys depend on the kind; any other value (a number, a
string, a list such as ``initial.r``) is replaced whole.  The parent's ``name`` and ``thesis``
(which figure of the thesis the file reproduces) are never inherited.  A parent may itself
extend another scenario (at most :data:`MAX_DEPTH` levels; a cycle is refused, naming its
files).

``extends`` is an embedded scenario's name (``sim-validate examples``) when there is one of that
name, else a scenario file, relative to the folder of the file that names it.  Relative paths
inside a parent file (``graph``, ``graphs``, ``sampling.schedule``) keep meaning the files next
to the parent: they are made absolute before the merge.

The embedded scenarios are the files of :func:`embedded_folder`, their only source.
"""

from __future__ import annotations

from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

from synth.graph import parse_text, read_data_file

from .exceptions import ScenarioError

__all__ = ["embedded_folder", "embedded_names", "embedded_text", "resolve_extends", "merge",
           "MAX_DEPTH"]

#: Longest chain of ``extends`` followed (a file, its parent, the parent's parent, ...): far
#: more than the embedded scenarios use (one level), small enough to stop a runaway chain.
MAX_DEPTH = 8
#: Keys that describe one file, not its set-up: never taken from a parent.
_NOT_INHERITED = ("name", "thesis")


def embedded_folder() -> Traversable:
    """The folder of the embedded scenario files (``sim_validate/data/scenarios``)."""
    return resources.files("sim_validate").joinpath("data", "scenarios")


def embedded_names() -> set[str]:
    """The names of the embedded scenarios (file names without ``.yaml``)."""
    return {p.name[:-5] for p in embedded_folder().iterdir() if p.name.endswith(".yaml")}


def embedded_text(name: str) -> str:
    """The YAML text of the embedded scenario ``name`` (as stored: ``extends`` not resolved)."""
    return embedded_folder().joinpath(f"{name}.yaml").read_text(encoding="utf-8")


def merge(parent: dict[str, Any], child: dict[str, Any]) -> dict[str, Any]:
    """``child``'s keys over ``parent``'s: mappings merged recursively, other values (and
    mappings with a ``kind`` key) replaced.

    Examples
    --------
    >>> merge({"collision": {"R": 2, "r": 0.25, "repulsion": True}, "duration": 60},
    ...       {"collision": {"repulsion": False}})
    {'collision': {'R': 2, 'r': 0.25, 'repulsion': False}, 'duration': 60}
    >>> merge({"formation": {"kind": "constant", "offsets": [[6, 6]]}},
    ...       {"formation": {"kind": "circular", "radius": 5}})
    {'formation': {'kind': 'circular', 'radius': 5}}
    """
    out = dict(parent)
    for key, value in child.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict) and "kind" not in value:
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def resolve_extends(data: Any, base: Path, where: str) -> Any:
    """``data`` with its ``extends`` chain merged in (``data`` itself when it has none).

    Parameters
    ----------
    data : object
        A scenario's parsed mapping (anything else is returned unchanged, for the caller's
        own error).
    base : pathlib.Path
        The folder against which a relative ``extends`` file is resolved.
    where : str
        The error prefix naming the scenario (``"path: "``).

    Raises
    ------
    ScenarioError
        An ``extends`` that is not a string, names neither an embedded scenario nor a
        readable scenario file, or makes a cycle or a chain longer than :data:`MAX_DEPTH`.
    """
    if not isinstance(data, dict) or "extends" not in data:
        return data
    return _resolve(data, base, where, chain=[])


def _resolve(data: dict[str, Any], base: Path, where: str, chain: list[str]) -> dict[str, Any]:
    child = {k: v for k, v in data.items() if k != "extends"}
    if "extends" not in data:
        return child
    target = data["extends"]
    if not isinstance(target, str) or not target:
        raise ScenarioError(f"{where}'extends' must name a scenario, got {target!r}")
    parent, parent_base, key = _load_parent(target, base, where)
    if key in chain:
        raise ScenarioError(f"{where}'extends' makes a cycle: {' -> '.join([*chain, key])}")
    if len(chain) >= MAX_DEPTH:
        raise ScenarioError(f"{where}'extends' chain longer than {MAX_DEPTH}: "
                            f"{' -> '.join([*chain, key])}")
    if not isinstance(parent, dict):
        raise ScenarioError(f"{where}'extends': {target} is not a scenario (not a mapping)")
    resolved = _resolve(parent, parent_base, f"{where}extends {target}: ", [*chain, key])
    for own in _NOT_INHERITED:
        resolved.pop(own, None)
    return merge(resolved, child)


def _load_parent(target: str, base: Path, where: str) -> tuple[Any, Path, str]:
    """The parsed parent, the folder its relative paths refer to, and its key in the chain."""
    if target in embedded_names():
        return parse_text(embedded_text(target), f"{target}.yaml"), Path("."), target
    path = Path(target) if Path(target).is_absolute() else base / target
    if not path.is_file():
        raise ScenarioError(f"{where}'extends': {target!r} is neither an embedded scenario nor "
                            f"a scenario file ({path}: no such file)")
    data = read_data_file(path, what="scenario file", error=ScenarioError)
    return _absolute_paths(data, path.parent), path.parent, str(path.resolve())


def _absolute_paths(data: Any, folder: Path) -> Any:
    """``graph``, ``graphs`` and ``sampling.schedule`` entries that name files next to the
    parent made absolute (example names and absolute paths left as they are)."""
    if not isinstance(data, dict):
        return data

    def fix(value: Any) -> Any:
        if isinstance(value, str) and not Path(value).is_absolute() and (folder / value).is_file():
            return str((folder / value).resolve())
        return value

    out = dict(data)
    if "graph" in out:
        out["graph"] = fix(out["graph"])
    if isinstance(out.get("graphs"), list):
        out["graphs"] = [fix(g) for g in out["graphs"]]
    if isinstance(out.get("sampling"), dict) and "schedule" in out["sampling"]:
        out["sampling"] = {**out["sampling"], "schedule": fix(out["sampling"]["schedule"])}
    return out
