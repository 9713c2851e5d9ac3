"""Embedded example networks from the thesis (see ``shared/thesis-examples.md``).

Each example is a graph file shipped in ``synth/data`` (in the graph-file format of
:mod:`synth.graph`, so it can be copied and edited) plus the sampling bounds and gains the thesis
uses with it.  A *set* of examples (the switching topologies of §2.5.2) is addressed by one name.

The default example is :data:`DEFAULT_EXAMPLE`, the ten-follower network of Figure 2.3 with
``tau_M = 0.1 s``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from .exceptions import InputError
from .graph import Network, load_graph_file, parse_graph_dict, parse_text

__all__ = [
    "Example",
    "EXAMPLES",
    "EXAMPLE_SETS",
    "DEFAULT_EXAMPLE",
    "get_example",
    "load_example",
    "example_text",
    "resolve_graphs",
    "Sampling",
    "resolve_sampling",
]


@dataclass(frozen=True)
class Example:
    """Metadata of an embedded example.

    Attributes
    ----------
    name : str
        Name by which it is loaded (also the file stem in ``synth/data``).
    source : str
        Where in the thesis it comes from.
    description : str
    tau_m, tau_M : float or None
        Sampling bounds of (2.12) used by the thesis (``None`` when the thesis gives none).
    gains : tuple of dict
        Gain sets ``{"theta", "lambda", "cbar"}`` the thesis simulates with.
    notes : str
        Where the extracted thesis text is damaged and what was chosen.
    dimension : int
        Spatial dimension ``m`` used by the thesis.
    """

    name: str
    source: str
    description: str
    tau_m: float | None
    tau_M: float | None
    gains: tuple = field(default_factory=tuple)
    notes: str = ""
    dimension: int = 1


EXAMPLES = {
    ex.name: ex
    for ex in [
        Example(
            "thesis-fig-2.3", "§2.4.2, Figure 2.3",
            "ten followers, leader pinned to followers 2 and 5 (the default example)",
            0.01, 0.1,
            ({"theta": 13.0, "lambda": 1.2, "cbar": 1.0},
             {"theta": 8.0, "lambda": 0.8, "cbar": 1.0}),
            "The extracted pinning matrix has a stray 1 in row 9; the text says only followers 2 "
            "and 5 see the leader, which is what is used.  H has eigenvalues 1 (x6) and 2 (x4).",
        ),
        Example(
            "thesis-fig-2.16-g1", "§2.5.2, Figure 2.16 (G1, substitute)",
            "switching set, topology G1: a chain 0->1->2->3->4",
            0.01, 0.2, ({"theta": 10.0, "lambda": 0.7, "cbar": 1.6},),
            "The matrices of Figure 2.16 were lost in extraction; this substitute has a spanning "
            "tree rooted at the leader as Assumption 25 requires.",
        ),
        Example(
            "thesis-fig-2.16-g2", "§2.5.2, Figure 2.16 (G2, substitute)",
            "switching set, topology G2: leader to 2; 2->1, 2->3, 3->4",
            0.01, 0.2, ({"theta": 10.0, "lambda": 0.7, "cbar": 1.6},),
            "Substitute topology (Figure 2.16 was lost).",
        ),
        Example(
            "thesis-fig-2.16-g3", "§2.5.2, Figure 2.16 (G3, substitute)",
            "switching set, topology G3: leader to 1 and 3; 1->2, 3->4",
            0.01, 0.2, ({"theta": 10.0, "lambda": 0.7, "cbar": 1.6},),
            "Substitute topology (Figure 2.16 was lost).",
        ),
        Example(
            "thesis-fig-3.2", "§3.2.3, Figure 3.2",
            "six followers for formation tracking, leader pinned to follower 1",
            0.01, 0.13, ({"theta": 11.0, "lambda": 1.0, "cbar": 1.0},),
            "Edges follow the printed Laplacian (follower 4 receives from 3 only; the text says "
            "1 and 3).  tau_m is not given; 10 ms as elsewhere.",
            dimension=2,
        ),
        Example(
            "thesis-fig-3.18", "§3.3.3, Figure 3.18",
            "four followers for collision-free formation, leader pinned to follower 1",
            0.01, 0.2, ({"theta": 10.0, "lambda": 0.6, "cbar": 1.0},), "", dimension=2,
        ),
        Example(
            "thesis-sec-4.7", "§4.7",
            "two robots in a chain 0->1->2 (consensus experiment)",
            None, None, (), "The thesis gives no sampling bounds for the robot experiments.",
        ),
        Example(
            "thesis-sec-4.10", "§4.10",
            "three robots in a cycle 3->1->2->3, leader pinned to robot 1",
            None, None, ({"theta": 5.0, "lambda": 0.4, "cbar": 1.0},),
            "The thesis gives no sampling bounds for the robot experiments.", dimension=2,
        ),
        Example(
            "thesis-sec-4.11", "§4.11, Figure 4.28",
            "four robots with collision avoidance (graph completed as in Figure 3.18)",
            None, None, ({"theta": 5.0, "lambda": 0.35, "cbar": 1.0},),
            "Only 'follower 4 receives from 2 and 3' survives of Figure 4.28; 1->2 and 2->3 are "
            "taken from Figure 3.18.  No sampling bounds are given.", dimension=2,
        ),
    ]
}

#: Names that stand for several graphs (a switching set, Theorem 29).
EXAMPLE_SETS = {
    "thesis-fig-2.16": ("thesis-fig-2.16-g1", "thesis-fig-2.16-g2", "thesis-fig-2.16-g3"),
}

#: The example used when no graph is given.
DEFAULT_EXAMPLE = "thesis-fig-2.3"


def get_example(name: str) -> Example:
    """Return the :class:`Example` called ``name`` or raise :class:`InputError`."""
    try:
        return EXAMPLES[name]
    except KeyError:
        raise InputError(
            f"unknown example {name!r} (known: {', '.join(sorted([*EXAMPLES, *EXAMPLE_SETS]))})"
        ) from None


def example_text(name: str) -> str:
    """The graph file of example ``name``, as text."""
    get_example(name)
    return resources.files("synth").joinpath("data", f"{name}.json").read_text(encoding="utf-8")


def load_example(name: str) -> Network:
    """Load the embedded example ``name`` as a :class:`~synth.graph.Network`."""
    text = example_text(name)
    source = f"example {name}"
    return parse_graph_dict(parse_text(text, f"{name}.json"), source=source, name=name)


def resolve_graphs(spec: str) -> list[tuple[Network, Example | None]]:
    """Resolve a GRAPH argument: a file path, an example name, or an example-set name.

    Returns
    -------
    list of (Network, Example or None)
        One entry per graph (several for an example set).

    Raises
    ------
    InputError
        If ``spec`` is neither an existing file nor a known example.
    """
    spec = str(spec)
    if spec in EXAMPLE_SETS:
        return [(load_example(n), EXAMPLES[n]) for n in EXAMPLE_SETS[spec]]
    if spec in EXAMPLES:
        return [(load_example(spec), EXAMPLES[spec])]
    path = Path(spec)
    if path.exists() or path.suffix.lower() in (".json", ".yaml", ".yml") or "/" in spec:
        return [(load_graph_file(path), None)]
    raise InputError(
        f"{spec}: neither a graph file nor an embedded example "
        f"(examples: {', '.join(sorted([*EXAMPLES, *EXAMPLE_SETS]))})"
    )



@dataclass(frozen=True)
class Sampling:
    """The sampling bounds a command runs with, and where each came from.

    Attributes
    ----------
    tau_m, tau_M : float
    tau_m_source, tau_M_source : str
        ``"--tau-m"`` / ``"--tau-M"`` when given on the command line, ``"example NAME"`` when
        taken from an embedded example, ``"default"`` for τ_m = 0 on a graph file.
    """

    tau_m: float
    tau_M: float
    tau_m_source: str
    tau_M_source: str

    def describe(self) -> str:
        """One line for reports: ``tau_m = 0.01 s (example thesis-fig-2.3), tau_M = ...``."""
        return (f"tau_m = {self.tau_m:g} s ({self.tau_m_source}), tau_M = {self.tau_M:g} s "
                f"({self.tau_M_source})")

    def as_dict(self) -> dict[str, Any]:
        return {"tau_m": self.tau_m, "tau_M": self.tau_M, "tau_m_source": self.tau_m_source,
                "tau_M_source": self.tau_M_source}


def resolve_sampling(graphs: Sequence[tuple[Network, Example | None]], tau_M: float | None = None,
                     tau_m: float | None = None) -> Sampling:
    """The one rule every command uses for (τ_m, τ_M) of (2.12).

    * ``τ_M``: the value given (``--tau-M``); otherwise the embedded examples' own value
      (all of them must carry the same); a graph file, or an example for which the thesis gives
      none, needs ``--tau-M``.
    * ``τ_m``: the value given (``--tau-m``); otherwise the examples' own value when every graph
      is an embedded example carrying the same one (whether or not ``--tau-M`` was given);
      otherwise 0.

    Parameters
    ----------
    graphs : list of (Network, Example or None)
        As returned by :func:`resolve_graphs`.
    tau_M, tau_m : float, optional
        The command-line values.

    Returns
    -------
    Sampling
        Validated by :func:`synth.validation.sampling_bounds` (``0 <= τ_m < τ_M``).

    Raises
    ------
    InputError
        Naming the graph that lacks a τ_M, or the bounds that conflict.
    """
    from .validation import positive_number, sampling_bounds

    examples = [ex for _, ex in graphs]
    tau_M_source = "--tau-M"
    if tau_M is None:
        if any(ex is None for ex in examples):
            name = next(net.label for net, ex in graphs if ex is None)
            raise InputError(f"--tau-M is required for graph file '{name}' (only embedded "
                             "examples carry their own tau_M)")
        missing = [ex.name for ex in examples if ex.tau_M is None]
        if missing:
            raise InputError(f"the thesis gives no tau_M for example '{missing[0]}': pass "
                             "--tau-M")
        known = sorted({ex.tau_M for ex in examples})
        if len(known) != 1:
            raise InputError(f"the examples have different tau_M ({known}): pass --tau-M")
        tau_M = known[0]
        tau_M_source = _example_source(examples)
    tau_m_source = "--tau-m"
    if tau_m is None:
        values = {None if ex is None else ex.tau_m for ex in examples}
        if len(values) == 1 and None not in values:
            tau_m = values.pop()
            tau_m_source = _example_source(examples)
        else:
            tau_m, tau_m_source = 0.0, "default"
    tau_M = positive_number(tau_M, "tau_M")
    if tau_m_source != "--tau-m" and tau_m >= tau_M:
        raise InputError(f"tau_M = {tau_M:g} s is not above the example's tau_m = {tau_m:g} s: "
                         "pass --tau-m as well")
    tau_m, tau_M = sampling_bounds(tau_m, tau_M)
    return Sampling(tau_m, tau_M, tau_m_source, tau_M_source)


def _example_source(examples):
    names = sorted({ex.name for ex in examples})
    return f"example {names[0]}" if len(names) == 1 else f"examples {', '.join(names)}"
