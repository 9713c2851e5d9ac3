r"""Grids of certificates over (θ, λ, c̄, τ_M): the library of ``synth sweep``.

A *sweep* evaluates the certificate engine (:func:`synth.certify.network.certify_network`) at every
point of a grid over any of the gains θ, λ, c̄ and the largest sampling interval τ_M, for one
graph, beside the reference that bounds every certificate from above: the synchronous
periodic limit of the point's gains (:func:`network_periodic_limit`).  On request it also
computes the largest certified τ_M of the gains, the attack bound of ``synth certify
--max-tau-M --attack`` (:func:`synth.attack.bracket`) and a seeded batch of asynchronous
simulations per point (a validator of :func:`synth.design.find_validator`).  The table goes
to disk and to a stability map (:mod:`synth.stability_map`).

Conventions are those of :mod:`synth.certify.loop`: ``a[i, j] = 1`` when follower i receives
follower j's position, the leader is agent 0, the loop is (2.17)–(2.19) with
``L_θ = [2θ, θ²]^T`` (so θ is in 1/s), ``K = [λ², 2λ]`` (λ in 1/s) and the coupling gain c̄
(no unit); every link samples with intervals in ``(τ_m, τ_M]`` (2.12).

The grid
--------
Each axis is a list ``1,2,3``, a range ``LO:HI:N`` (N points from LO to HI, evenly spaced) or
``LO:HI:Nlog`` (N points, evenly spaced in ``log``) (:func:`parse_axis`); an axis not given
takes the value the target carries (:func:`resolve_target`: an embedded example's first
thesis gains and its τ_M, a scenario file's gains and sampling; a graph file carries none).
The points are the product of the axes, θ slowest and τ_M fastest; point ``k`` is the ``k``-th
of that product.

Two campaigns
-------------
The quantities that depend on the gains only — the periodic limit, the largest certified τ_M,
the attack bound — are computed once per distinct triple (θ, λ, c̄), not once per point: a
first campaign (:mod:`synth.campaign`) has one task per triple (:data:`GAIN_COLUMNS`), the
second one task per point (:data:`POINT_COLUMNS`), whose rows repeat their triple's values so
that the point table stands alone.  With a folder ``DIR`` the point campaign lives in ``DIR``
(``manifest.json``, ``rows.csv``, ``results.csv``: the table) and the triple campaign in
``DIR/gains``; ``resume`` continues both, and a folder of a sweep with other parameters is
refused before anything is written.  The triple campaign runs in this process unless it holds
expensive work (``max_tau`` or ``attack``): the periodic limit alone takes milliseconds.

Screen
------
Synchronous periodic sampling with a period ``h`` in ``(τ_m, τ_M]`` is one admissible
schedule, so a point whose τ_M reaches the first unstable period of its gains (``τ_m < h* <=
τ_M``; every ``h*`` reported is an unstable period, exactly) cannot be certified by any method:
with ``screen=True`` (the default) no LMI is solved there and the row says why.

Outputs
-------
With a folder: the point table (``results.csv``, streamed as ``rows.csv``), the triple table
(``gains/results.csv``), :data:`SUMMARY_FILE` (counts, the best point, the axes, the map's
periodic-limit curve) and the stability map ``stability-map.png`` / ``.svg``, each written
atomically.  Without one nothing is written (the command prints the table or the JSON).
Everything in them is a function of the parameters: no timing, and the same bytes whatever the
engine or the number of workers.

Cost
----
Measured on the default example (2 cores, one process each): a certified point about 0.25 s
(the certificate and its decay-rate bisection, 6 distinct blocks), a point that is not
certified about 0.05 s, a screened point nothing; the periodic limit of a triple about 0.02 s;
``max_tau`` 0.3–1.4 s per triple; ``attack`` 1.5–3.5 min per triple (:func:`synth.attack.
bracket`: several schedule searches); a simulated run 0.03–0.08 s.  The 20 x 20 (θ, τ_M) grid
of ``benchmarks/bench_sweep.py`` takes 26 s with two workers on an idle machine (80 s on a
busy one).

Examples
--------
>>> parse_axis("0.05:0.2:4", "--tau-M").values
(0.05, 0.1, 0.15000000000000002, 0.2)
>>> parse_axis("1:100:3log", "--theta").values
(1.0, 10.0, 100.0)
>>> from synth.examples import load_example
>>> h = network_periodic_limit(load_example("thesis-fig-2.3"), 13.0, 1.2, 1.0)
>>> bool(0.195 < h <= 0.2)
True
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .campaign import Campaign, Column, Engine, Row, prepare_folder, run_campaign
from .exceptions import InputError

if TYPE_CHECKING:
    from .certify.split import BlockData
    from .graph import Network
    from .progress import Progress

__all__ = ["AXES", "AXIS_OPTIONS", "AxisSpec", "parse_axis", "Target",
           "resolve_target", "SweepSpec", "sweep_spec", "map_axes", "SweepResult", "run_sweep",
           "network_periodic_limit", "evaluate_gains", "evaluate_point", "format_sweep",
           "GAIN_COLUMNS", "POINT_COLUMNS", "PERIODIC_RTOL", "MAX_POINTS", "SUMMARY_FILE",
           "GAINS_FOLDER"]

#: The axes of a sweep, in the order of the grid's product (the last varies fastest).
AXES = ("theta", "lambda", "cbar", "tau_M")
#: The command-line option of each axis (named in error messages).
AXIS_OPTIONS = {"theta": "--theta", "lambda": "--lambda", "cbar": "--cbar", "tau_M": "--tau-M"}
#: Largest number of grid points (a guard against a typing slip such as ``1:2:100000``).
MAX_POINTS = 100_000
#: The summary written beside the table, and the folder of the per-triple campaign.
SUMMARY_FILE = "sweep.json"
GAINS_FOLDER = "gains"

#: Relative resolution of :func:`network_periodic_limit`.
PERIODIC_RTOL = 1e-3
#: Periods of the first pass of :func:`network_periodic_limit` (a grid up to the horizon), of
#: each refinement pass, the first horizon (s), the horizon beyond which the limit is reported
#: as infinite (s), and the period below which the loop counts as unstable at every period.
_COARSE_STEPS, _REFINE_STEPS = 200, 50
_HORIZON, _HORIZON_LIMIT, _H_FLOOR = 2.0, 1e3, 1e-6
#: Any certified rate below ln(10⁶)/60 s gives the design validator its longest runs (60 s):
#: the rate passed for a point that is not certified, whose runs are judged on convergence
#: alone.
_UNCERTIFIED_RATE = 1e-3
#: Gain values of the map's periodic-limit curve on a single panel (about 0.05 s each).
_FINE = 32

#: The per-triple table (campaign "synth sweep (gains)", folder ``DIR/gains``).
#:
#: ``gains`` the triple's index (θ slowest); ``theta``, ``lambda``, ``cbar`` the gains;
#: ``abscissa`` the largest real part of an eigenvalue of the loop under continuous
#: measurement (:func:`synth.certify.split.continuous_abscissa`, 1/s; negative exactly when
#: continuous-time consensus holds); ``periodic_limit`` :func:`network_periodic_limit` (s; empty:
#: stable at every period up to 1000 s); ``tau_M_max`` the largest certified τ_M (s,
#: bisection to 0.5 %, 0 when nothing is certified; only with ``max_tau`` or ``attack``);
#: ``attack_tau`` the smallest τ_M at which :func:`synth.attack.bracket` found a destabilising
#: schedule (s; an upper bound on the true limit; empty when not asked, when nothing is
#: certified, or when no schedule was found), ``attack_kind`` that schedule's family and
#: ``attack_searched`` the largest τ_M the search tried (s).
GAIN_COLUMNS = (Column("gains", "int"), Column("theta"), Column("lambda"), Column("cbar"),
                Column("abscissa"), Column("periodic_limit"), Column("tau_M_max"),
                Column("attack_tau"), Column("attack_kind", "str"), Column("attack_searched"))

#: The point table (campaign "synth sweep", the folder's ``results.csv``).
#:
#: ``point`` the index in the grid; ``gains`` the index of its triple in :data:`GAIN_COLUMNS`;
#: ``theta``, ``lambda``, ``cbar``, ``tau_M`` the point; ``certified`` the engine's verdict
#: (re-verified in numpy) for every schedule with intervals in ``(τ_m, τ_M]``; ``method`` the
#: certificate's method (per block, as ``synth certify`` reports it; ``screen`` when no LMI was
#: solved); ``status`` the verdict in words; ``decay_rate`` the certified decay rate (1/s,
#: bisection to 2 %; empty when not certified); ``margin`` the certificate's verified margin
#: (the smallest relative margin of its LMIs; empty when not certified); ``periodic_limit``,
#: ``tau_M_max``, ``attack_tau`` the triple's (:data:`GAIN_COLUMNS`); ``periodic_ratio``
#: ``τ_M / periodic_limit`` (at least 1: no certificate can exist); ``tau_M_ratio``
#: ``τ_M / tau_M_max`` (with ``max_tau``); with ``runs``: ``runs`` simulated asynchronous runs
#: (:data:`synth.design.VALIDATOR_GROUP`; 60 s long at a point not certified, ``ln(10⁶)/α``
#: clipped to [10, 60] s at a certified rate α), ``failed_runs`` those that did not converge
#: (diverged, or a final ``Σ ||e_i||`` above 10⁻³ of its peak), ``diverged_runs`` those that
#: diverged, ``measured_rate`` the worst measured decay rate of ``Σ ||e_i|| / (1 + t)^{d-1}``
#: (1/s, ``d`` the certificate's cascade depth) and ``validation_passed``, on a certified
#: point, whether the runs bear out the certificate's claim: none diverged and the measured
#: rate is at least 0.8 of the certified one (empty for a point not certified, or certified
#: with rate 0).  A certified point may have failed runs and still pass: a slow certified rate
#: does not promise 10⁻³ within 60 s.
POINT_COLUMNS = (Column("point", "int"), Column("gains", "int"), Column("theta"),
                 Column("lambda"), Column("cbar"), Column("tau_M"),
                 Column("certified", "bool"), Column("method", "str"), Column("status", "str"),
                 Column("decay_rate"), Column("margin"), Column("periodic_limit"),
                 Column("periodic_ratio"), Column("tau_M_max"), Column("tau_M_ratio"),
                 Column("attack_tau"), Column("runs", "int"), Column("failed_runs", "int"),
                 Column("diverged_runs", "int"), Column("measured_rate"),
                 Column("validation_passed", "bool"))


# ------------------------------------------------------------------------------------ the grid
@dataclass(frozen=True)
class AxisSpec:
    """One axis of the grid.

    Attributes
    ----------
    name : str
        One of :data:`AXES`.
    values : tuple of float
        In the order given (a range: increasing).
    text : str
        What was given (``LO:HI:N``, a list), or the default's origin.
    spacing : {"list", "linear", "log", "default"}
    """

    name: str
    values: tuple[float, ...]
    text: str
    spacing: str

    def as_dict(self) -> dict[str, Any]:
        """The axis in the summary (``sweep.json``)."""
        return {"values": list(self.values), "spec": self.text, "spacing": self.spacing}


def _number(text: str, option: str, spec: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{option} {spec!r}: {text.strip()!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{option} {spec!r}: {text.strip()!r} is not a finite number")
    return value


def parse_axis(text: str, option: str) -> AxisSpec:
    """Parse one axis of the grid: ``1,2,3``, ``LO:HI:N`` or ``LO:HI:Nlog``.

    Parameters
    ----------
    text : str
    option : str
        The option it came from, named in every error (``--theta``).

    Returns
    -------
    AxisSpec
        Values finite and > 0 (gains and τ_M are positive), without repetitions.

    Raises
    ------
    InputError
        One line naming the option and the value: an empty grid, a non-numeric value, a range
        with ``LO >= HI`` or fewer than 2 points, a value that is not > 0.
    """
    name = next((a for a, o in AXIS_OPTIONS.items() if o == option), option.lstrip("-"))
    spec = str(text).strip()
    if not spec:
        raise InputError(f"{option} {text!r}: empty grid (give a value, a list 1,2,3 or a "
                         "range LO:HI:N)")
    if ":" in spec:
        return _parse_range(name, spec, option)
    return _parse_list(name, spec, option)


def _parse_range(name: str, spec: str, option: str) -> AxisSpec:
    """The axis ``LO:HI:N`` or ``LO:HI:Nlog`` (see :func:`parse_axis`)."""
    parts = spec.split(":")
    if len(parts) != 3:
        raise InputError(f"{option} {spec!r}: a range is LO:HI:N (or LO:HI:Nlog)")
    lo, hi = _number(parts[0], option, spec), _number(parts[1], option, spec)
    n, log = _range_count(parts[2], option, spec)
    if not lo < hi:
        raise InputError(f"{option} {spec!r}: LO must be below HI ({lo:g} >= {hi:g})")
    if lo <= 0:
        raise InputError(f"{option} {spec!r}: values must be > 0, got LO = {lo:g}")
    if n > MAX_POINTS:
        raise InputError(f"{option} {spec!r}: {n} points exceed the limit of {MAX_POINTS}")
    grid = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    grid[0], grid[-1] = lo, hi  # the ends exactly as given (geomspace rounds them)
    return AxisSpec(name, tuple(float(v) for v in grid), spec, "log" if log else "linear")


def _range_count(text: str, option: str, spec: str) -> tuple[int, bool]:
    """``(N, log)`` of a range's third part ``N`` or ``Nlog`` (at least 2 points)."""
    count = text.strip()
    log = count.lower().endswith("log")
    count = count[:-3] if log else count
    try:
        n = int(count)
    except ValueError:
        raise InputError(f"{option} {spec!r}: the number of points {text.strip()!r} is "
                         "not an integer") from None
    if n < 2:
        raise InputError(f"{option} {spec!r}: a range needs at least 2 points, got {n} "
                         "(give a single value instead)")
    return n, log


def _parse_list(name: str, spec: str, option: str) -> AxisSpec:
    """The axis of a list ``1,2,3`` or a single value (see :func:`parse_axis`)."""
    items = spec.split(",")
    if any(not item.strip() for item in items):
        raise InputError(f"{option} {spec!r}: an empty item in the list")
    values = tuple(_number(item, option, spec) for item in items)
    bad = next((v for v in values if v <= 0), None)
    if bad is not None:
        raise InputError(f"{option} {spec!r}: values must be > 0, got {bad:g}")
    if len(set(values)) != len(values):
        raise InputError(f"{option} {spec!r}: a value is repeated")
    return AxisSpec(name, values, spec, "list")


# ---------------------------------------------------------------------------------- the target
@dataclass(frozen=True)
class Target:
    """What a sweep runs on: one graph and the defaults it carries.

    Attributes
    ----------
    network : Network
    description : str
        ``example NAME``, ``graph file PATH`` or ``scenario PATH`` (reports, messages).
    defaults : dict
        Axis name -> value for the axes the target fixes when not swept (may be empty).
    tau_m : float or None
        The target's τ_m (None: 0 unless ``--tau-m`` is given).
    """

    network: Network
    description: str
    defaults: dict[str, float] = field(default_factory=dict)
    tau_m: float | None = None


def resolve_target(spec: str | PathLike[str] | None = None) -> Target:
    """The graph of ``spec`` and its defaults.

    Parameters
    ----------
    spec : str, optional
        An embedded example (default :data:`synth.examples.DEFAULT_EXAMPLE`): its first thesis
        gains and its τ_m, τ_M; a graph file: no defaults; a scenario file (a mapping with a
        ``graph`` key, ``sim-validate``'s schema): its graph (relative to the file's folder),
        ``gains`` and ``sampling.tau_m`` / ``sampling.tau_M``.

    Raises
    ------
    InputError
        An unknown name, a set of graphs (a sweep takes one), an unreadable file.
    GraphError
        A graph without a spanning tree rooted at the leader, or whose H is not a nonsingular
        M-matrix.
    """
    from .examples import DEFAULT_EXAMPLE, EXAMPLE_SETS, resolve_graphs
    from .graph import read_data_file
    from .theorem24 import check_network

    spec = str(spec) if spec is not None else DEFAULT_EXAMPLE
    if spec in EXAMPLE_SETS:
        raise InputError(f"{spec}: a switching set; synth sweep takes one graph")
    path = Path(spec)
    scenario = None
    if path.is_file():
        data = read_data_file(path, what="graph or scenario file")
        if isinstance(data, dict) and ("graph" in data or "graphs" in data):
            scenario = data
    if scenario is None:
        graphs = resolve_graphs(spec)
        if len(graphs) != 1:
            raise InputError(f"{spec}: expected one graph, not a switching set")
        network, example = graphs[0]
        check_network(network)
        if example is None:
            return Target(network, f"graph file {spec}")
        defaults = dict(zip(("theta", "lambda", "cbar"),
                            (example.gains[0][k] for k in ("theta", "lambda", "cbar"))))\
            if example.gains else {}
        if example.tau_M is not None:
            defaults["tau_M"] = example.tau_M
        return Target(network, f"example {example.name}", defaults, example.tau_m)
    return _scenario_target(path, scenario)


def _scenario_target(path: Path, data: Mapping[str, Any]) -> Target:
    """The graph, gains and sampling bounds of a scenario file (``sim-validate``'s schema for
    those three sections; the rest of the scenario does not enter a certificate)."""
    from .examples import resolve_graphs
    from .theorem24 import check_network

    if "graphs" in data:
        raise InputError(f"{path}: a switching scenario ('graphs'); synth sweep takes one graph")
    graph = data["graph"]
    if not isinstance(graph, str):
        raise InputError(f"{path}: 'graph' must be a file name or an example name")
    local = path.parent / graph
    graphs = resolve_graphs(str(local) if local.exists() else graph)
    if len(graphs) != 1:
        raise InputError(f"{path}: graph {graph!r} is a switching set; synth sweep takes one")
    network = graphs[0][0]
    check_network(network)
    defaults = {}
    gains = data.get("gains") or {}
    sampling = data.get("sampling") or {}
    if not isinstance(gains, dict) or not isinstance(sampling, dict):
        raise InputError(f"{path}: 'gains' and 'sampling' must be mappings")
    for axis, section, key in (("theta", gains, "theta"), ("lambda", gains, "lambda"),
                               ("cbar", gains, "cbar"), ("tau_M", sampling, "tau_M")):
        if key in section:
            defaults[axis] = _scenario_number(path, section[key], key)
    tau_m = sampling.get("tau_m")
    return Target(network, f"scenario {path}", defaults,
                  None if tau_m is None else _scenario_number(path, tau_m, "tau_m"))


def _scenario_number(path: Path, value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or value < 0:
        raise InputError(f"{path}: {key} must be a finite number >= 0, got {value!r}")
    return float(value)


# ---------------------------------------------------------------------------- the specification
@dataclass(frozen=True)
class SweepSpec:
    """Everything the rows of a sweep depend on, validated (:func:`sweep_spec`).

    Attributes
    ----------
    target : Target
    axes : dict
        Axis name -> :class:`AxisSpec`, for every name of :data:`AXES`.
    tau_m : float
    method : str
        A method of :data:`synth.certify.network.NETWORK_METHODS`.
    screen : bool
        Solve no LMI where τ_M reaches the periodic limit (see the module docstring).
    max_tau : bool
        Compute the largest certified τ_M of every triple.
    attack : bool
        Compute the attack bound of every triple (implies ``max_tau``).
    runs, seed : int
        Simulated runs per point (0: none) and their base seed (the same seeds at every point;
        0 without runs).
    validator : str or None
        The validator's qualified name (``runs > 0``).
    x, y : str
        The axes of the stability map.
    """

    target: Target
    axes: dict[str, AxisSpec]
    tau_m: float
    method: str = "auto"
    screen: bool = True
    max_tau: bool = False
    attack: bool = False
    runs: int = 0
    seed: int = 0
    validator: str | None = None
    x: str = "theta"
    y: str = "tau_M"

    @property
    def network(self) -> Network:
        """The target's graph."""
        return self.target.network

    def triples(self) -> list[tuple[float, ...]]:
        """The distinct (θ, λ, c̄), θ slowest: the tasks of the triple campaign."""
        return list(itertools.product(*(self.axes[a].values for a in AXES[:3])))

    def points(self) -> list[tuple[Any, ...]]:
        """``(point, triple index, θ, λ, c̄, τ_M)`` in grid order."""
        taus = self.axes["tau_M"].values
        return [(k * len(taus) + t, k, *g, tau) for k, g in enumerate(self.triples())
                for t, tau in enumerate(taus)]

    @property
    def n_points(self) -> int:
        """Points of the grid."""
        return math.prod(len(self.axes[a].values) for a in AXES)

    @property
    def n_tasks(self) -> int:
        """Tasks of both campaigns (the length of a progress bar)."""
        return len(self.triples()) + self.n_points

    def parameters(self) -> dict[str, Any]:
        """The JSON parameters every row depends on (a resume folder must hold the same)."""
        net = self.network
        return {"graph": net.name, "edges": [list(e) for e in net.edges],
                "pinning": [float(b) for b in net.pinning],
                "axes": {a: list(self.axes[a].values) for a in AXES}, "tau_m": self.tau_m,
                "method": self.method, "screen": self.screen, "max_tau_M": self.max_tau,
                "attack": self.attack, "runs": self.runs, "seed": self.seed,
                "validator": self.validator}


def map_axes(axes: Mapping[str, AxisSpec], x: str | None = None,
             y: str | None = None) -> tuple[str, str]:
    """The two axes of the stability map: those given, else the first two of :data:`AXES`
    with more than one value (completed in :data:`AXES` order).

    Raises
    ------
    InputError
        An unknown axis, or the same axis twice.
    """
    for option, value in (("--x", x), ("--y", y)):
        if value is not None and value not in AXES:
            raise InputError(f"{option} {value!r}: not an axis (valid: {', '.join(AXES)})")
    if x is not None and x == y:
        raise InputError(f"--x and --y are both {x!r}: the map needs two different axes")
    varying = [a for a in AXES if len(axes[a].values) > 1]
    order = [a for a in varying + [a for a in AXES if a not in varying] if a not in (x, y)]
    x = x if x is not None else order.pop(0)
    y = y if y is not None else next(a for a in order if a != x)
    return x, y


def sweep_spec(target: Target, grids: Mapping[str, str | None], tau_m: float | None = None,
               method: str = "auto", screen: bool = True, max_tau: bool = False,
               attack: bool = False, runs: int = 0, seed: int = 0, x: str | None = None,
               y: str | None = None) -> SweepSpec:
    """Validate a sweep's inputs once, before any work (every error is one line, exit 2).

    Parameters
    ----------
    target : Target
    grids : dict
        Axis name -> the text of its option (:func:`parse_axis`) or None (the target's
        default).
    tau_m : float, optional
        Default: the target's, else 0.
    method, screen, max_tau, attack, runs, seed, x, y
        See :class:`SweepSpec`.

    Returns
    -------
    SweepSpec

    Raises
    ------
    InputError
        A bad grid, a missing axis without a default, τ_M values not above τ_m, an unknown
        method, a loop too large for the method or the attack, no validator installed.
    """
    from .certify.network import NETWORK_METHODS, check_size
    from .validation import nonnegative_number

    axes = _grid_axes(target, grids)
    if tau_m is None:
        tau_m = target.tau_m if target.tau_m is not None else 0.0
    tau_m = nonnegative_number(tau_m, "tau_m")
    _check_tau_M(axes["tau_M"], tau_m)
    if method not in NETWORK_METHODS:
        raise InputError(f"unknown method {method!r} for a network (valid: "
                         f"{', '.join(NETWORK_METHODS)})")
    check_size(target.network, method)
    if attack:
        _check_attack_size(target.network)
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 0:
        raise InputError(f"--validate must be a number of runs >= 1, got {runs!r}")
    validator = _validator_name() if runs else None
    x, y = map_axes(axes, x, y)
    return SweepSpec(target, axes, tau_m, method, bool(screen), bool(max_tau or attack),
                     bool(attack), int(runs), int(seed) if runs else 0, validator, x, y)


def _grid_axes(target: Target, grids: Mapping[str, str | None]) -> dict[str, AxisSpec]:
    """Every axis of :data:`AXES`: parsed from ``grids``, else the target's default; at most
    :data:`MAX_POINTS` points in all."""
    unknown = sorted(set(grids) - set(AXES))
    if unknown:
        raise InputError(f"unknown sweep axes {unknown} (valid: {', '.join(AXES)})")
    axes: dict[str, AxisSpec] = {}
    for axis in AXES:
        text = grids.get(axis)
        if text is not None:
            axes[axis] = parse_axis(text, AXIS_OPTIONS[axis])
        elif axis in target.defaults:
            axes[axis] = AxisSpec(axis, (float(target.defaults[axis]),), target.description,
                                  "default")
        else:
            what = "gains" if axis != "tau_M" else "tau_M"
            raise InputError(f"{target.description} carries no {what}: give "
                             f"{AXIS_OPTIONS[axis]} (a value, a list 1,2,3 or a range LO:HI:N)")
        bad = next((v for v in axes[axis].values if not v > 0), None)
        if bad is not None:
            raise InputError(f"{AXIS_OPTIONS[axis]}: values must be > 0, got {bad:g} "
                             f"({axes[axis].text})")
    n = math.prod(len(a.values) for a in axes.values())
    if n > MAX_POINTS:
        raise InputError(f"the grid has {n} points, above the limit of {MAX_POINTS}")
    return axes


def _check_tau_M(axis: AxisSpec, tau_m: float) -> None:
    """Every τ_M of the grid in the supported range and above ``τ_m``."""
    from .validation import TAU_M_RANGE

    low, high = TAU_M_RANGE
    for tau in axis.values:
        if not low <= tau <= high:
            raise InputError(f"--tau-M {axis.text}: {tau:g} s is outside the supported "
                             f"range [{low:g}, {high:g}] s")
        if not tau > tau_m:
            raise InputError(f"--tau-M {axis.text}: {tau:g} s is not above tau_m = "
                             f"{tau_m:g} s (give --tau-m)")


def _check_attack_size(network: Network) -> None:
    """Refuse ``--attack`` on a loop above :data:`synth.attack.ATTACK_STATE_LIMIT` states."""
    from .attack import ATTACK_STATE_LIMIT
    from .certify.network import loop_size

    states = sum(loop_size(network))
    if states > ATTACK_STATE_LIMIT:
        raise InputError(f"--attack: the loop of {network.label} has {states} "
                         f"states, above the {ATTACK_STATE_LIMIT} the schedule search "
                         "accepts")


def _validator_name() -> str:
    """The qualified name of the installed simulation validator (``--validate``)."""
    from .design import VALIDATOR_GROUP, find_validator

    found = find_validator()
    if found is None:
        raise InputError(f"--validate: no simulation validator is installed (entry-point "
                         f"group '{VALIDATOR_GROUP}')")
    return f"{found.__module__}.{found.__qualname__}"


# --------------------------------------------------------------------------- the periodic limit
def _distinct_blocks(network: Network) -> list[BlockData]:
    """The distinct strongly connected blocks of ``network`` (:func:`synth.certify.split.
    block_data`), in dependency order: the synchronous loop is a cascade of them."""
    from .certify.loop import scc_order
    from .certify.split import block_data

    seen, blocks = set(), []
    for nodes in scc_order(network):
        block = block_data(network, nodes)
        if block.signature() not in seen:
            seen.add(block.signature())
            blocks.append(block)
    return blocks


def network_periodic_limit(network: Network, theta: float, lam: float, cbar: float,
                           rel_tol: float = PERIODIC_RTOL,
                           blocks: Sequence[BlockData] | None = None) -> float:
    """The synchronous periodic limit of the whole network: the first period ``h*`` at which
    synchronous periodic sampling of every link is unstable, to a relative ``rel_tol``.

    The synchronous loop is a cascade of the follower graph's strongly connected blocks, so
    its monodromy is block-triangular and ``h*`` is the smallest over the blocks of
    :func:`synth.certify.split.first_unstable_period` (the exact modal reduction, one 5-state mode
    per eigenvalue of the block's H and one link observer).  A grid of 200 periods up to 2 s
    finds the first unstable period (the horizon grows tenfold while none is, up to 1000 s;
    it shrinks while the first grid point already is); passes of 50 periods between the last
    stable and the first unstable period then shrink the bracket below ``rel_tol · h*``.

    ``blocks`` (optional) are the network's :func:`_distinct_blocks`, when the caller has them.

    Returns
    -------
    float
        ``h*`` (s): an unstable period, exactly (the monodromy has an eigenvalue of modulus
        >= 1 there), with the periods of the grids below it stable; the true limit lies within
        ``rel_tol · h*`` below it.  ``inf`` when every period up to 1000 s is stable, 0 when
        the loop is unstable at every period down to 1 µs (its continuous-time loop is not
        Hurwitz).

    Notes
    -----
    Like :func:`synth.certify.split.periodic_limit`, which it refines, it checks grids: a window of
    instability narrower than the first grid's step below ``h*`` would be missed.  It is a
    reference for the certificates (no sampling with intervals up to ``τ_M >= h*`` can be
    certified, since periodic sampling at ``h*`` is admissible), not a certificate.

    No other function computes this for a whole network: :func:`synth.certify.tune.screen` checks a
    few multiples of τ_M only, and :func:`synth.certify.split.periodic_limit` one block at a fixed
    grid resolution.
    """
    from .certify.split import first_unstable_period

    blocks = _distinct_blocks(network) if blocks is None else blocks

    def first(periods: NDArray[np.float64]) -> float:
        found = math.inf
        for b in blocks:  # each block only below the first unstable period found so far
            below = periods[periods < found]
            if below.size:
                found = min(found, first_unstable_period(b, theta, lam, cbar, below))
        return found

    horizon = _HORIZON
    h1 = first(np.linspace(horizon / _COARSE_STEPS, horizon, _COARSE_STEPS))
    while math.isinf(h1):
        horizon *= 10.0
        if horizon > _HORIZON_LIMIT:
            return math.inf
        h1 = first(np.linspace(horizon / _COARSE_STEPS, horizon, _COARSE_STEPS))
    step = horizon / _COARSE_STEPS
    while h1 <= step * (1 + 1e-12):  # the first grid point: zoom into (0, h1]
        if h1 < _H_FLOOR:
            return 0.0
        horizon = h1
        step = horizon / _COARSE_STEPS
        h1 = first(np.linspace(step, horizon, _COARSE_STEPS))
    lower = h1 - step   # stable (a grid point before the first unstable one)
    while h1 - lower > rel_tol * h1:
        grid = np.linspace(lower, h1, _REFINE_STEPS + 1)[1:]
        found = first(grid)  # at most h1, which is unstable
        lower = found - (h1 - lower) / _REFINE_STEPS
        h1 = found
    return float(h1)


def _abscissa(blocks: Sequence[BlockData], theta: float, lam: float, cbar: float) -> float:
    from .certify.split import continuous_abscissa

    return max(continuous_abscissa(b, theta, lam, cbar) for b in blocks)


# --------------------------------------------------------------------------------- the tasks
def evaluate_gains(context: Mapping[str, Any], params: Mapping[str, Any]) -> Row:
    """One triple (θ, λ, c̄): a row of :data:`GAIN_COLUMNS` (the task of the first campaign).

    ``context``: ``network``, ``tau_m``, ``method``, ``max_tau``, ``attack``, ``start`` (the τ_M
    the largest-τ_M bisection starts from: the grid's smallest).
    """
    network = context["network"]
    theta, lam, cbar = params["theta"], params["lambda"], params["cbar"]
    blocks = _distinct_blocks(network)   # once for both
    row = {"gains": params["gains"], "theta": theta, "lambda": lam, "cbar": cbar,
           "abscissa": _abscissa(blocks, theta, lam, cbar),
           "periodic_limit": network_periodic_limit(network, theta, lam, cbar, blocks=blocks)}
    if context["max_tau"]:
        from .certify.network import certify_network

        cert = certify_network(network, theta, lam, cbar, context["start"], context["tau_m"],
                               context["method"], max_tau=True)
        row["tau_M_max"] = cert.tau_M_max
        if context["attack"]:
            from .attack import bracket

            found = bracket(network, theta, lam, cbar, context["tau_m"], cert.tau_M_max)
            if found is not None:
                row.update(attack_tau=found["min_tau"], attack_kind=found["kind"],
                           attack_searched=found.get("searched_at",
                                                     found.get("searched_up_to")))
    return row


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def evaluate_point(context: Mapping[str, Any], params: Mapping[str, Any]) -> Row:
    """One point (θ, λ, c̄, τ_M): a row of :data:`POINT_COLUMNS` (the task of the second
    campaign).

    ``context``: ``network``, ``tau_m``, ``method``, ``screen``, ``runs``, ``seed`` and
    ``gains`` (the rows of the triple campaign, by index).
    """
    from .certify.network import certify_network

    network, tau_m = context["network"], context["tau_m"]
    g = context["gains"][params["gains"]]
    theta, lam, cbar, tau_M = (params[a] for a in AXES)
    limit = g["periodic_limit"]
    row = {"point": params["point"], "gains": params["gains"], "theta": theta, "lambda": lam,
           "cbar": cbar, "tau_M": tau_M, "periodic_limit": limit,
           "periodic_ratio": _ratio(tau_M, limit), "tau_M_max": g.get("tau_M_max"),
           "tau_M_ratio": _ratio(tau_M, g.get("tau_M_max")), "attack_tau": g.get("attack_tau")}
    depth = 1
    if context["screen"] and limit is not None and tau_m < limit <= tau_M:
        row.update(certified=False, method="screen",
                   status=f"not certified: synchronous periodic sampling with period "
                   f"{limit:.6g} s <= tau_M is unstable (exact; no LMI solved)")
    else:
        cert = certify_network(network, theta, lam, cbar, tau_M, tau_m, context["method"],
                               decay=True)
        depth = int(cert.cascade_depth)
        row.update(certified=bool(cert.certified), method=cert.method, status=cert.status)
        if cert.certified:
            row.update(decay_rate=cert.decay_rate if cert.decay_rate is not None else 0.0,
                       margin=cert.margin)
    if context["runs"]:
        row.update(_validation(context, row, depth))
    return row


def _validation(context: Mapping[str, Any], row: Mapping[str, Any], depth: int) -> Row:
    """The validator's batch at a point: ``runs``, ``failed_runs``, ``measured_rate``,
    ``validation_passed`` (see :data:`POINT_COLUMNS`)."""
    from .design import ValidationRequest, find_validator

    validator = find_validator()
    assert validator is not None   # sweep_spec refuses runs without one
    certified = row["certified"] and row.get("decay_rate")
    rate = row["decay_rate"] if certified else _UNCERTIFIED_RATE
    report = validator(ValidationRequest(
        context["network"], {"theta": row["theta"], "lambda": row["lambda"],
                             "cbar": row["cbar"]},
        context["tau_m"], row["tau_M"], float(rate), context["runs"], context["seed"],
        None, None, depth))
    diverged = sum(f["diverged_at"] is not None for f in report["failures"])
    measured = report["worst_adjusted_rate"]
    # the certificate's claim on the runs: none diverges, none decays slower than allowed (not
    # the validator's "passed", which also asks every run to reach 1e-3 of its peak within a
    # run of at most 60 s: a certified rate below ln(1e6)/60 s does not promise that)
    holds = diverged == 0 and measured is not None and measured >= report["threshold"]
    return {"runs": report["runs"], "failed_runs": report["runs"] - report["converged"],
            "diverged_runs": diverged, "measured_rate": measured,
            "validation_passed": bool(holds) if certified else None}


# ------------------------------------------------------------------------------------ running
@dataclass
class SweepResult:
    """The rows of a sweep and what is drawn from them.

    Attributes
    ----------
    spec : SweepSpec
    gains : dict
        Triple index -> row of :data:`GAIN_COLUMNS`.
    points : dict
        Point index -> row of :data:`POINT_COLUMNS`.
    boundary : list of dict
        The periodic-limit curves of the map (:func:`_boundary`), when a folder was written.
    files : list of str
        The files written beside the table (names relative to the folder).
    """

    spec: SweepSpec
    gains: dict[int, Row]
    points: dict[int, Row]
    boundary: list[dict[str, Any]] = field(default_factory=list)
    files: list[str] = field(default_factory=list)

    @property
    def certified(self) -> int:
        """The number of certified points."""
        return sum(bool(r["certified"]) for r in self.points.values())

    @property
    def contradicted(self) -> list[int]:
        """Certified points whose simulated runs contradict the certificate's claim (a run
        diverged, or decayed slower than allowed: ``validation_passed`` false)."""
        return [r["point"] for r in self.points.values() if r["validation_passed"] is False]

    def exit_status(self) -> int:
        """0 when some point is certified and no simulation contradicts a certificate, else 3.
        """
        return 0 if self.certified and not self.contradicted else 3

    def as_dict(self, points: bool = False) -> dict[str, Any]:
        """The summary (``sweep.json``); with ``points``, every row too (``--json``)."""
        s = self.spec
        rows = list(self.points.values())
        screened = sum(r["method"] == "screen" for r in rows)
        beyond = sum(r["periodic_ratio"] is not None and r["periodic_ratio"] >= 1 for r in rows)
        best = max((r for r in rows if r["certified"]), key=lambda r: r["decay_rate"] or 0.0,
                   default=None)
        d = {"campaign": "synth sweep", "graph": s.network.name,
             "target": s.target.description, "followers": s.network.N, "tau_m": s.tau_m,
             "method": s.method, "screen": s.screen,
             "axes": {a: s.axes[a].as_dict() for a in AXES},
             "map": {"x": s.x, "y": s.y}, "points": len(rows), "certified": self.certified,
             "screened": screened, "beyond_periodic_limit": beyond,
             "best": None if best is None else {k: best[k] for k in (
                 "point", "theta", "lambda", "cbar", "tau_M", "decay_rate", "margin",
                 "method")},
             "gains": [dict(r) for r in self.gains.values()],
             "max_tau_M": s.max_tau, "attack": s.attack,
             "validation": None if not s.runs else {
                 "runs_per_point": s.runs, "seed": s.seed, "validator": s.validator,
                 "points_with_failed_runs": sum(bool(r["failed_runs"]) for r in rows),
                 "failed_runs": sum(r["failed_runs"] or 0 for r in rows),
                 "diverged_runs": sum(r["diverged_runs"] or 0 for r in rows),
                 "certified_points_contradicted": self.contradicted},
             "table": "results.csv", "files": list(self.files),
             "columns": [c.name for c in POINT_COLUMNS]}
        if points:
            d["rows"] = [dict(r) for r in rows]
        return d


def _campaigns(spec: SweepSpec) -> tuple[Campaign, Campaign]:
    parameters = spec.parameters()
    return (Campaign("synth sweep (gains)", "gains", GAIN_COLUMNS, parameters),
            Campaign("synth sweep", "point", POINT_COLUMNS, parameters, passed="certified"))


def _prepare_folder(directory: str | PathLike[str], campaign: Campaign, n_points: int,
                    resume: bool) -> bool:
    """Check (``resume``) or create the sweep's folder before either campaign writes.

    The point campaign's manifest is the sweep's identity: a fresh folder gets it first (so
    that the triple campaign's subfolder does not make it "not empty"), a resumed one must
    hold the same (:func:`synth.campaign.prepare_folder`).  Returns whether the triple
    campaign is to be resumed.
    """
    prepare_folder(directory, campaign, n_points, resume, what="sweep")
    return bool(resume) and (Path(directory) / GAINS_FOLDER / "manifest.json").is_file()


def run_sweep(spec: SweepSpec, jobs: int = 1, scheduler: str | None = None,
              directory: str | PathLike[str] | None = None, resume: bool = False,
              progress: Progress | None = None) -> SweepResult:
    """Run a sweep: the triple campaign, then the point campaign, then the map.

    Parameters
    ----------
    spec : SweepSpec
    jobs : int
        Worker processes (1: in this process).  The triple campaign runs in this process
        unless it computes the largest certified τ_M or the attack bound.
    scheduler : str, optional
        An existing Dask scheduler (:func:`synth.campaign.run_campaign`).
    directory : path, optional
        The folder of the table (see the module docstring), of :data:`SUMMARY_FILE` and of the
        stability map (``stability-map.png`` and ``.svg``, :mod:`synth.stability_map`).
        Without it nothing is written.
    resume : bool
        Continue the sweep in ``directory``.
    progress : synth.progress.Progress or None
        One line for both campaigns (:attr:`SweepSpec.n_tasks` steps).

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        A folder that is not empty (without ``resume``), a resume folder of another sweep.
    synth.campaign.CampaignError
        A task raised.
    """
    gain_campaign, point_campaign = _campaigns(spec)
    gains_resume = False
    if directory is not None:
        gains_resume = _prepare_folder(directory, point_campaign, spec.n_points, resume)
    expensive = spec.max_tau or spec.attack
    triples = spec.triples()
    context = {"network": spec.network, "tau_m": spec.tau_m, "method": spec.method,
               "max_tau": spec.max_tau, "attack": spec.attack,
               "start": min(spec.axes["tau_M"].values)}
    tasks = [(k, {"gains": k, "theta": t, "lambda": lam, "cbar": c})
             for k, (t, lam, c) in enumerate(triples)]
    points_tasks = [(p, {"point": p, "gains": k, "theta": t, "lambda": lam, "cbar": c,
                         "tau_M": tau}) for p, k, t, lam, c, tau in spec.points()]
    # one engine for both campaigns: a local cluster starts once (in the background while the
    # cheap triple phase runs here), not once per campaign
    with Engine(min(jobs, len(points_tasks)), scheduler, preload=(__name__,)) as engine:
        if progress is not None:
            progress.describe("synth sweep: gains")
        gains = run_campaign(gain_campaign, evaluate_gains, context, tasks,
                             engine=engine if expensive else Engine(1),
                             directory=None if directory is None
                             else Path(directory) / GAINS_FOLDER,
                             resume=gains_resume, progress=progress)
        context = {"network": spec.network, "tau_m": spec.tau_m, "method": spec.method,
                   "screen": spec.screen, "runs": spec.runs, "seed": spec.seed, "gains": gains}
        if progress is not None:
            progress.describe("synth sweep: points")
        points = run_campaign(point_campaign, evaluate_point, context, points_tasks,
                              engine=engine, directory=directory,
                              resume=directory is not None, progress=progress)
    result = SweepResult(spec, gains, points)
    if directory is not None:
        if progress is not None:
            progress.describe("synth sweep: stability map")
        _write_outputs(result, Path(directory))
    return result


def _boundary(spec: SweepSpec, gains: Mapping[int, Row]) -> list[dict[str, Any]]:
    """The periodic-limit curves of the map when τ_M is one of its axes: per panel (a value of
    each other swept gain), ``{"fixed": {axis: value}, "axis": the map's gain axis, "values":
    [...], "periodic_limit": [...]}``: on a single panel at :data:`_FINE` values across the gain
    axis's range plus the grid's (a smooth line), else at the grid's values; the grid's own
    limits are taken from ``gains``."""
    if "tau_M" not in (spec.x, spec.y):
        return []
    axis = spec.x if spec.y == "tau_M" else spec.y
    others = [a for a in AXES[:3] if a != axis]
    values = spec.axes[axis].values
    lo, hi = min(values), max(values)
    combos = list(itertools.product(*(spec.axes[a].values for a in others)))
    fine = set(values)
    if len(values) > 1 and len(combos) == 1:  # one panel: a smooth curve is worth _FINE limits
        fine |= set(float(v) for v in (np.geomspace(lo, hi, _FINE) if spec.axes[axis].spacing
                                       == "log" else np.linspace(lo, hi, _FINE)))
    known = {(r["theta"], r["lambda"], r["cbar"]): r["periodic_limit"] for r in gains.values()}
    curves = []
    for combo in combos:
        fixed = dict(zip(others, combo))
        xs, hs = [], []
        for v in sorted(fine):
            g = {**fixed, axis: v}
            key = (g["theta"], g["lambda"], g["cbar"])
            h = known[key] if key in known else _memo_limit(spec.network, *key)
            xs.append(v)
            hs.append(h if h is not None and math.isfinite(h) else None)
        curves.append({"fixed": fixed, "axis": axis, "values": xs, "periodic_limit": hs})
    return curves


#: Periodic limits of the map's curves already computed in this process (a pure function of
#: the graph and the gains: a resumed or repeated sweep draws the same curve without them).
_LIMITS: dict[tuple[Any, ...], float] = {}
_LIMITS_SIZE = 10_000


def _memo_limit(network: Network, theta: float, lam: float, cbar: float) -> float:
    key = (tuple(network.edges), tuple(float(b) for b in network.pinning), theta, lam, cbar)
    if key not in _LIMITS:
        if len(_LIMITS) >= _LIMITS_SIZE:
            _LIMITS.clear()
        _LIMITS[key] = network_periodic_limit(network, theta, lam, cbar)
    return _LIMITS[key]


def _write_outputs(result: SweepResult, directory: Path) -> None:
    """``stability-map.png``, ``stability-map.svg`` and ``sweep.json`` (last), atomically."""
    from .fileio import write_json
    from .stability_map import MAP_STEM, plot_stability_map

    spec = result.spec
    result.boundary = _boundary(spec, result.gains)
    fixed = {a: spec.axes[a].values[0] for a in AXES if len(spec.axes[a].values) == 1
             and a not in (spec.x, spec.y)}
    title = (f"synth sweep: {spec.network.name}, {result.certified} of {len(result.points)} "
             "points certified")
    paths = plot_stability_map(
        list(result.points.values()), directory / f"{MAP_STEM}.png", x=spec.x, y=spec.y,
        log_axes=[a for a in (spec.x, spec.y) if spec.axes[a].spacing == "log"],
        title=title, fixed=fixed, tau_m=spec.tau_m, method=spec.method,
        boundary=result.boundary, runs=spec.runs)
    result.files = [p.name for p in paths] + [SUMMARY_FILE]
    summary = result.as_dict()
    summary["boundary"] = result.boundary
    write_json(directory / SUMMARY_FILE, summary)


# ---------------------------------------------------------------------------------- the text
def _fmt(value: float | None, spec: str = ".4g") -> str:
    return "-" if value is None else format(value, spec)


def format_sweep(result: SweepResult, directory: str | PathLike[str] | None = None) -> str:
    """The table of a sweep as text (one line per point) under a header line; with
    ``directory``, a last line naming the files written there."""
    s = result.spec
    counts = " x ".join(f"{len(s.axes[a].values)} {a}" for a in AXES
                        if len(s.axes[a].values) > 1) or "1 point"
    fixed = ", ".join(f"{a} = {s.axes[a].values[0]:g}" for a in AXES
                      if len(s.axes[a].values) == 1)
    lines = [f"synth sweep: {s.network.name} ({s.target.description}), tau_m = {s.tau_m:g} s, "
             f"method {s.method}; {len(result.points)} points ({counts})"
             + (f", {fixed}" if fixed else "") + f"; {result.certified} certified"]
    head = (f"{'theta':>9} {'lambda':>9} {'cbar':>9} {'tau_M':>9}  {'cert':<4} {'decay':>8} "
            f"{'margin':>9} {'periodic':>9} {'ratio':>6}")
    if s.max_tau:
        head += f" {'tau_M max':>9}"
    if s.attack:
        head += f" {'attack':>9}"
    if s.runs:
        head += f" {'failed':>7}"
    lines.append(head)
    for r in result.points.values():
        line = (f"{r['theta']:>9.4g} {r['lambda']:>9.4g} {r['cbar']:>9.4g} {r['tau_M']:>9.4g}  "
                f"{'yes' if r['certified'] else 'no':<4} {_fmt(r['decay_rate']):>8} "
                f"{_fmt(r['margin'], '.3g'):>9} {_fmt(r['periodic_limit']):>9} "
                f"{_fmt(r['periodic_ratio'], '.3g'):>6}")
        if s.max_tau:
            line += f" {_fmt(r['tau_M_max']):>9}"
        if s.attack:
            line += f" {_fmt(r['attack_tau']):>9}"
        if s.runs:
            line += f" {r['failed_runs']:>3}/{r['runs']:<3}"
        lines.append(line)
    lines.append("decay: certified decay rate (1/s); periodic: synchronous periodic limit (s); "
                 "ratio: tau_M / periodic limit (>= 1: no certificate can exist)")
    if result.contradicted:
        lines.append(f"SIMULATION CONTRADICTS the certificate at points "
                     f"{', '.join(map(str, result.contradicted))}")
    if directory is not None:
        lines.append(f"written to {directory}: results.csv (the table), "
                     f"{', '.join(result.files)}, {GAINS_FOLDER}/results.csv (per gain triple)")
    return "\n".join(lines)
