"""Embedded scenarios that reproduce the thesis's simulation figures.

Each is a scenario file in ``sim_validate/data/scenarios`` (the format of
:mod:`sim_validate.scenario`), runnable by name with ``sim-validate run NAME`` and listed by
``sim-validate examples``.  Initial conditions, which the thesis draws at random, are seeded.
"""

import re

from synth.graph import parse_text

from .exceptions import ScenarioError
from .inheritance import embedded_names, embedded_text
from .scenario import Scenario, parse_scenario

__all__ = ["scenario_names", "scenario_text", "load_example_scenario", "resolve_scenario"]


def scenario_names() -> list[str]:
    """Names of the embedded scenarios, in natural order (figure 2.8 before 2.10, then by
    variant: ``thesis-fig-3.20-square-static`` before ``...-square-static-no-repulsion``)."""
    names = list(embedded_names())

    def key(name):
        return [(0, int(chunk), "") if chunk.isdigit() else (1, 0, chunk)
                for chunk in re.split(r"(\d+)", name) if chunk]

    return sorted(names, key=key)


def scenario_text(name: str) -> str:
    """The YAML text of embedded scenario ``name``, as stored (a variant's ``extends`` names
    its parent: :mod:`sim_validate.inheritance`)."""
    if name not in scenario_names():
        raise ScenarioError(f"unknown scenario {name!r} (known: {', '.join(scenario_names())})")
    return embedded_text(name)


def load_example_scenario(name: str, seed: int | None = None) -> Scenario:
    """Load the embedded scenario ``name`` as a :class:`~sim_validate.scenario.Scenario`."""
    text = scenario_text(name)
    return parse_scenario(parse_text(text, f"{name}.yaml"), source=f"scenario {name}",
                          name=name, seed=seed)


def resolve_scenario(spec: str, seed: int | None = None) -> Scenario:
    """A scenario file path or an embedded scenario name (``seed``: see load_scenario)."""
    from pathlib import Path

    from .scenario import load_scenario

    if spec in scenario_names():
        return load_example_scenario(spec, seed)
    path = Path(spec)
    if path.exists() or path.suffix.lower() in (".yaml", ".yml", ".json"):
        return load_scenario(path, seed)
    from .robots.examples import robot_scenario_names

    raise ScenarioError(f"{spec}: neither a scenario file nor an embedded scenario "
                        f"(known: {', '.join(scenario_names() + robot_scenario_names())})")
