"""Scenarios: everything a simulation needs, from a YAML/JSON file or from Python.

A scenario file (YAML or JSON, the same keys) looks like::

    name: fig-2.12                    # optional
    graph: thesis-fig-2.3            # an embedded example's name, or a graph file
    gains: {theta: 13, lambda: 1.2, cbar: 1}
    sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}      # or: schedule: recorded.csv
    leader: {r0: [0], v0: [5], input: {kind: sinusoid, amplitude: 0.0625, frequency: 0.25}}
    initial: {seed: 3}               # or: r: [[...], ...], v: [[...], ...]  (one row per follower)
    duration: 60
    output_dt: 0.01

Keys
----
``graph``
    A graph file (relative paths are resolved against the scenario file's folder) or an
    embedded example (``synth examples``).  For switching, ``graphs: [g1, g2, ...]`` (or an
    example-set name) with a ``switching`` section.
``gains``
    ``theta``, ``lambda``, ``cbar`` (all > 0).
``sampling``
    ``tau_m``, ``tau_M`` (``0 <= tau_m < tau_M``), ``seed`` (random schedule, default 0),
    optionally ``schedule: FILE.csv`` (a recorded schedule, validated against the graph and the
    bounds) and ``packet_loss: p`` (each sample dropped with probability p).
``leader``
    ``r0``, ``v0`` (lists of m numbers, default zeros) and ``input``: ``{kind: zero}``,
    ``{kind: constant, value: [..]}``, ``{kind: sinusoid, amplitude, frequency (rad/s),
    phase}``.  Python callers may pass any callable through :class:`LeaderInput`.
``initial``
    ``seed`` (positions uniform in ``[-spread, spread]`` with ``spread`` default 10, velocities
    uniform in ``[-velocity_spread, velocity_spread]`` default 1), or explicit ``r`` and ``v``
    (one row of m numbers per follower); optionally ``r_hat``, ``v_hat`` as
    ``{"i,j": [..]}`` maps of observer initial estimates (default zero).
``formation``
    ``{kind: constant, offsets: [[..], ...]}`` or ``{kind: circular, radius, rate, phases}``
    (phases default ``2π(i-1)/N``).
``switching``
    ``{times: [...], modes: [...]}`` (modes index ``graphs``, 0-based) or
    ``{dwell: τ_d, average_dwell: τ_a, chatter: N0, seed: s}`` to generate one.
``collision``
    ``{R: 2, r: 0.25, repulsion: true, force: false}``: the collision-avoidance law (3.15)
    with the detection radius R (Assumption 38) and the safety radius r of (3.11)
    (``R > 2r > 0``).  ``repulsion: false`` simulates (3.7) alone and only reports the
    distances.  Assumption 40 (initial distances and desired-formation distances above R,
    checked by :func:`synth.collision.check_assumption_40`) must hold unless ``force: true``,
    which runs anyway and flags the run (``scenario.collision.assumption_40``).
``extends``
    An embedded scenario or a scenario file whose keys this file starts from; the file's own
    keys are merged over them (:mod:`sim_validate.inheritance`).
``duration``, ``output_dt`` (``0 < output_dt <= duration``), ``dimension`` (m; default: the
    common length of ``leader.r0``, ``leader.v0`` and the rows of ``initial.r``/``v``, else 1;
    when they disagree, the error names the key that differs).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from synth.collision import Assumption40
from synth.collision import check_radii as _synth_check_radii
from synth.examples import resolve_graphs
from synth.exceptions import InputError
from synth.graph import Network, read_data_file

from .exceptions import ScenarioError
from .inheritance import resolve_extends
from .model import Gains, LoopModel
from .schedule import Schedule
from .signals import Formation, LeaderInput
from .switching import SwitchingSignal

__all__ = ["Scenario", "load_scenario", "parse_scenario", "random_initial_state", "problem_scale",
           "CollisionSettings", "assumption_40_of", "check_radii"]

_TOP_KEYS = {"name", "description", "graph", "graphs", "gains", "sampling", "leader", "initial",
             "formation", "switching", "duration", "output_dt", "dimension", "thesis",
             "collision"}


# ---------------------------------------------------------------------- the collision section
def check_radii(R: float, r: float) -> tuple[float, float]:
    """:func:`synth.collision.check_radii` (``R > 2r > 0``, finite numbers; the radii of
    (3.11)), raising :class:`~sim_validate.exceptions.ScenarioError` instead of its
    :class:`~synth.exceptions.InputError` (same message).

    Examples
    --------
    >>> check_radii(2, 0.25)
    (2.0, 0.25)
    """
    try:
        return _synth_check_radii(R, r)
    except InputError as exc:
        raise ScenarioError(str(exc)) from exc


@dataclass(frozen=True)
class CollisionSettings:
    """The ``collision`` section of a scenario: the law (3.15) and its radii.

    Attributes
    ----------
    R, r : float
        Detection radius (Assumption 38) and safety radius of (3.11), ``R > 2r > 0``.
    repulsion : bool
        Add the repulsion (3.14) to the formation law, as in (3.15) (default True); False
        simulates (3.7) alone but still reports the inter-agent distances.
    force : bool
        Run even when Assumption 40 fails (the run is then flagged).
    assumption_40 : synth.collision.Assumption40 or None
        Filled in by :class:`~sim_validate.scenario.Scenario` from the scenario's initial state
        and formation.
    """

    R: float
    r: float
    repulsion: bool = True
    force: bool = False
    assumption_40: Assumption40 | None = None

    def __post_init__(self) -> None:
        R, r = check_radii(self.R, self.r)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "r", r)
        for name in ("repulsion", "force"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ScenarioError(f"collision.{name} must be true or false, got "
                                    f"{getattr(self, name)!r}")
            object.__setattr__(self, name, bool(getattr(self, name)))

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dictionary."""
        return {"R": self.R, "r": self.r, "repulsion": self.repulsion, "force": self.force,
                "assumption_40": None if self.assumption_40 is None else
                self.assumption_40.as_dict()}


def assumption_40_of(sc: Scenario) -> Assumption40:
    """Assumption 40 for a scenario: initial positions, the leader's ``r0`` and the formation.

    A constant formation is checked as it is, a circular one on a grid of one period
    (:data:`synth.collision.PERIOD_SAMPLES` points; its desired distances do not change with
    time, the grid only confirms it), a callable one on the same number of points over the
    run, and "no formation" puts every follower on the leader (so the assumption fails).

    Without ``collision.force`` the check is :func:`synth.collision.check_assumption_40`, whose
    one-line error (the closest offending pair and its distance) becomes a
    :class:`~sim_validate.exceptions.ScenarioError`; with it, the status is returned as is.

    Returns
    -------
    synth.collision.Assumption40
    """
    from synth.collision import PERIOD_SAMPLES, assumption_40, check_assumption_40

    col = cast(CollisionSettings, sc.collision)  # called for a scenario with a collision section
    N, m = sc.N, sc.m
    form = sc.formation
    if form.kind in ("none", "constant") or (form.kind == "circular"
                                            and form.params["rate"] == 0):
        grid, times = form.offsets(0.0, N, m)[0], None
    else:
        span = (2 * np.pi / abs(form.params["rate"]) if form.kind == "circular"
                else sc.duration)
        times = np.arange(PERIOD_SAMPLES) * (span / PERIOD_SAMPLES)
        grid = form.offsets_many(times, N, m)[0]
    check = assumption_40 if col.force else check_assumption_40
    try:
        return check(sc.r_init, sc.leader_r0, grid, col.R, times=times)
    except InputError as exc:
        hint = " (set collision.force: true to run anyway)" if str(exc).startswith(
            "Assumption 40") else ""
        raise ScenarioError(f"{exc}{hint}") from None


@dataclass
class Scenario:
    """A validated simulation scenario (see the module docstring for the file form).

    Attributes
    ----------
    networks : list of Network
        One graph, or the graphs of a switching set.
    gains : Gains
    tau_m, tau_M : float
    seed : int
        Seed of the random sampling schedule (and of packet loss).
    schedule : Schedule or None
        A recorded schedule (overrides the random one).
    packet_loss : float
    leader_r0, leader_v0 : ndarray, shape (m,)
    leader_input : LeaderInput
    r_init, v_init : ndarray, shape (N, m)
    rhat_init, vhat_init : ndarray, shape (L, m)
        Initial observer estimates, per link of :class:`~sim_validate.model.LoopModel`.
    formation : Formation
    switching : SwitchingSignal or None
    duration, output_dt : float
    collision : CollisionSettings or None
        The collision-avoidance law (3.15) and its radii (None: no collision section); its
        ``assumption_40`` is (re)computed here, and a violation raises unless ``force``.
    """

    networks: list[Network]
    gains: Gains
    tau_m: float
    tau_M: float
    duration: float
    output_dt: float
    leader_r0: np.ndarray
    leader_v0: np.ndarray
    leader_input: LeaderInput
    r_init: np.ndarray
    v_init: np.ndarray
    # None: zeros, filled in by __post_init__
    rhat_init: np.ndarray = None  # type: ignore[assignment]
    vhat_init: np.ndarray = None  # type: ignore[assignment]
    seed: int = 0
    schedule: Schedule | None = None
    packet_loss: float = 0.0
    formation: Formation = field(default_factory=Formation.none)
    switching: SwitchingSignal | None = None
    name: str = "scenario"
    description: str = ""
    thesis: dict[str, Any] = field(default_factory=dict)
    collision: CollisionSettings | None = None

    def __post_init__(self) -> None:
        m = self._check_leader()
        N = self.networks[0].N
        self._check_initial_state(N, m)
        self._check_times()
        if not 0 <= self.packet_loss < 1:
            raise ScenarioError(f"packet_loss must be in [0, 1), got {self.packet_loss!r}")
        for name, arr in (("initial r", self.r_init), ("initial v", self.v_init),
                          ("leader r0", self.leader_r0), ("leader v0", self.leader_v0)):
            if not np.all(np.isfinite(arr)):
                raise ScenarioError(f"{name} must be finite")
        self.formation.check_consistency(N, m, self.duration)
        if self.formation.active:
            self.formation.offsets(0.0, N, m)  # shape checks
        if self.collision is not None:
            if not isinstance(self.collision, CollisionSettings):
                raise ScenarioError(f"collision must be a CollisionSettings, got "
                                    f"{type(self.collision).__name__}")
            self.collision = replace(self.collision, assumption_40=assumption_40_of(self))

    def _check_leader(self):
        """The leader's initial state as float vectors of one size m (returned)."""
        self.leader_r0 = np.atleast_1d(np.asarray(self.leader_r0, dtype=float))
        self.leader_v0 = np.atleast_1d(np.asarray(self.leader_v0, dtype=float))
        m = self.leader_r0.size
        if self.leader_v0.size != m:
            raise ScenarioError(f"leader r0 has {m} components but v0 has {self.leader_v0.size}")
        return m

    def _check_initial_state(self, N, m):
        """The followers' initial state as (N, m) arrays; the observers' default to zero."""
        self.r_init = np.asarray(self.r_init, dtype=float).reshape(N, m) \
            if np.size(self.r_init) == N * m else _bad_shape("initial r", self.r_init, N, m)
        self.v_init = np.asarray(self.v_init, dtype=float).reshape(N, m) \
            if np.size(self.v_init) == N * m else _bad_shape("initial v", self.v_init, N, m)
        L = LoopModel(self.networks, self.gains).n_links
        if self.rhat_init is None:
            self.rhat_init = np.zeros((L, m))
        if self.vhat_init is None:
            self.vhat_init = np.zeros((L, m))

    def _check_times(self):
        """``tau_M``, ``duration``, ``output_dt`` finite and > 0, ``output_dt <= duration``,
        ``0 <= tau_m < tau_M``."""
        for name, value in (("tau_M", self.tau_M), ("duration", self.duration),
                            ("output_dt", self.output_dt)):
            if not np.isfinite(value) or value <= 0:
                raise ScenarioError(f"{name} must be finite and > 0, got {value!r}")
        if self.output_dt > self.duration:
            raise ScenarioError(f"output_dt = {self.output_dt!r} s is longer than the duration = "
                                f"{self.duration!r} s (need output_dt <= duration)")
        if not np.isfinite(self.tau_m) or not 0 <= self.tau_m < self.tau_M:
            raise ScenarioError(f"need 0 <= tau_m < tau_M, got tau_m = {self.tau_m!r}, "
                                f"tau_M = {self.tau_M!r}")

    @property
    def N(self) -> int:
        """The number of followers."""
        return self.networks[0].N

    @property
    def m(self) -> int:
        """The spatial dimension."""
        return self.leader_r0.size

    @property
    def network(self) -> Network:
        """The first (for a fixed topology, the only) graph."""
        return self.networks[0]

    @property
    def delta0(self) -> float:
        """The leader-input bound δ0 of Assumption 17."""
        return self.leader_input.delta0

    def with_changes(self, **changes: Any) -> Scenario:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)


def _bad_shape(name, value, N, m):
    raise ScenarioError(f"{name} must have one row of {m} numbers per follower ({N} rows), got "
                        f"{np.shape(value)}")


def random_initial_state(
    N: int, m: int, seed: int | None, spread: float = 10.0, velocity_spread: float = 1.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Positions uniform in ``[-spread, spread]``, velocities in ``[-velocity_spread, ...]``."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-spread, spread, (N, m)), rng.uniform(-velocity_spread, velocity_spread,
                                                               (N, m))


def load_scenario(path: str | os.PathLike, seed: int | None = None) -> Scenario:
    """Read a scenario file (YAML or JSON) and return a :class:`Scenario`.

    ``seed`` overrides the sampling seed and, for random initial states, their seed.
    """
    path = Path(path)
    data = read_data_file(path, what="scenario file", error=ScenarioError)
    return parse_scenario(data, source=str(path), base=path.parent, name=path.stem, seed=seed)


def parse_scenario(data: Any, source: str = "scenario", base: str | os.PathLike | None = None,
                   name: str | None = None, seed: int | None = None) -> Scenario:
    """Build a :class:`Scenario` from its dictionary form (see the module docstring).

    ``seed`` (optional) overrides ``sampling.seed`` and, when the initial state is random,
    ``initial.seed``.  An ``extends`` key is resolved first (:mod:`sim_validate.inheritance`;
    a relative file is looked up in ``base``).  The sections are read in the order below, so
    that a file with several faults is refused for the first of them.
    """
    where = f"{source}: "
    base = Path(base) if base is not None else Path(".")
    data = resolve_extends(data, base, where)
    if not isinstance(data, dict):
        raise ScenarioError(f"{where}a scenario must be a mapping")
    _refuse_unknown(data, _TOP_KEYS, where, "")
    networks = _graphs(data, base, where)
    N = networks[0].N
    gains = _gains(data, where)
    tau_m, tau_M, sampling_seed, schedule, packet_loss = _sampling(data, base, where, seed)
    m, r0, v0, leader_input = _leader(data, where)
    init = _section(data, "initial", where, _INITIAL_KEYS)
    r_init, v_init = _initial_state(init, N, m, where, seed)
    duration = _num(data.get("duration", 60.0), "duration", where)
    output_dt = _num(data.get("output_dt", 0.01), "output_dt", where)
    rhat, vhat = _initial_estimates(init, LoopModel(networks, gains), m, where)
    formation = _formation(data.get("formation"), N, m, where)
    switching = _switching(data, len(networks), duration, where)
    thesis = data.get("thesis") or {}
    if not isinstance(thesis, dict):
        raise ScenarioError(f"{where}'thesis' must be a mapping")
    collision = _collision(data.get("collision"), where)
    try:
        return Scenario(networks, gains, tau_m, tau_M, duration, output_dt, r0, v0, leader_input,
                        r_init, v_init, rhat, vhat, sampling_seed, schedule, packet_loss,
                        formation, switching, str(data.get("name", name or "scenario")),
                        str(data.get("description", "")), thesis, collision)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}{exc}") from None


def _refuse_unknown(mapping, allowed, where, section):
    """Refuse keys of ``mapping`` outside ``allowed``, naming them and the allowed ones."""
    unknown = sorted(set(mapping) - allowed)
    if unknown:
        raise ScenarioError(f"{where}{section}unknown key{'s' if len(unknown) > 1 else ''} "
                            f"{', '.join(map(repr, unknown))} "
                            f"(allowed: {', '.join(sorted(allowed))})")


def _graphs(data, base, where):
    """The networks of ``graph`` or ``graphs`` (files relative to ``base``, or example
    names), each with a spanning tree rooted at the leader."""
    if "graph" in data and "graphs" in data:
        raise ScenarioError(f"{where}give either 'graph' or 'graphs', not both")
    specs = data.get("graphs", data.get("graph"))
    if specs is None:
        raise ScenarioError(f"{where}missing key 'graph'")
    specs = specs if isinstance(specs, list) else [specs]
    networks = []
    for spec in specs:
        if not isinstance(spec, str):
            raise ScenarioError(f"{where}a graph must be a file name or example name, got {spec!r}")
        candidate = base / spec
        target = str(candidate) if candidate.exists() else spec
        try:
            networks.extend(n for n, _ in resolve_graphs(target))
        except InputError as exc:
            raise ScenarioError(f"{where}{exc}") from None
    for net in networks:
        try:
            net.check_spanning_tree()
        except InputError as exc:
            raise ScenarioError(f"{where}{exc}") from None
    return networks


def _gains(data, where):
    """The ``gains`` section: θ, λ and c̄, all required."""
    gains_d = _section(data, "gains", where, {"theta", "lambda", "cbar"}, required=True)
    for key in ("theta", "lambda", "cbar"):
        if key not in gains_d:
            raise ScenarioError(f"{where}gains: missing '{key}'")
    try:
        return Gains(_num(gains_d["theta"], "gains.theta", where),
                     _num(gains_d["lambda"], "gains.lambda", where),
                     _num(gains_d["cbar"], "gains.cbar", where))
    except InputError as exc:
        raise ScenarioError(f"{where}{exc}") from None


def _sampling(data, base, where, seed_override):
    """The ``sampling`` section: ``(tau_m, tau_M, seed, schedule or None, packet_loss)``."""
    from .schedule import read_schedule_csv

    samp = _section(data, "sampling", where, {"tau_m", "tau_M", "seed", "schedule",
                                              "packet_loss"}, required=True)
    if "tau_M" not in samp:
        raise ScenarioError(f"{where}sampling: missing 'tau_M'")
    tau_M = _num(samp["tau_M"], "sampling.tau_M", where)
    tau_m = _num(samp.get("tau_m", 0.0), "sampling.tau_m", where)
    seed = _int(samp.get("seed", 0), "sampling.seed", where)
    if seed_override is not None:
        seed = int(seed_override)
    schedule = None
    if "schedule" in samp:
        schedule = read_schedule_csv(base / str(samp["schedule"]))
    packet_loss = _num(samp.get("packet_loss", 0.0), "sampling.packet_loss", where)
    return tau_m, tau_M, seed, schedule, packet_loss


def _leader(data, where):
    """The dimension m and the ``leader`` section: ``(m, r0, v0, leader_input)``."""
    lead = _section(data, "leader", where, {"r0", "v0", "input"})
    dim = data.get("dimension")
    m = _int(dim, "dimension", where) if dim is not None else _inferred_dimension(
        lead, _section(data, "initial", where, _INITIAL_KEYS), where)
    if m < 1:
        raise ScenarioError(f"{where}dimension must be >= 1")
    r0 = _vec(lead.get("r0", [0.0] * m), m, "leader.r0", where)
    v0 = _vec(lead.get("v0", [0.0] * m), m, "leader.v0", where)
    leader_input = _leader_input(lead.get("input", {"kind": "zero"}), m, where)
    return m, r0, v0, leader_input


def _initial_state(init, N, m, where, seed_override):
    """The followers' initial positions and velocities: given (``r`` and ``v``) or drawn
    (:func:`random_initial_state`)."""
    if "r" in init or "v" in init:
        if not ("r" in init and "v" in init):
            raise ScenarioError(f"{where}initial: give both 'r' and 'v'")
        return (_matrix(init["r"], N, m, "initial.r", where),
                _matrix(init["v"], N, m, "initial.v", where))
    init_seed = _int(init.get("seed", 0), "initial.seed", where)
    if seed_override is not None:
        init_seed = int(seed_override)
    return random_initial_state(
        N, m, init_seed,
        _num(init.get("spread", 10.0), "initial.spread", where),
        _num(init.get("velocity_spread", 1.0), "initial.velocity_spread", where))


def _initial_estimates(init, model, m, where):
    """The observers' initial estimates per link (``initial.r_hat`` / ``v_hat``, zero by
    default)."""
    rhat = np.zeros((model.n_links, m))
    vhat = np.zeros((model.n_links, m))
    for key, arr in (("r_hat", rhat), ("v_hat", vhat)):
        for link_text, value in (init.get(key) or {}).items():
            link = _link(link_text, where)
            if link not in model.index:
                raise ScenarioError(f"{where}initial.{key}: unknown link {link_text!r}")
            arr[model.index[link]] = _vec(value, m, f"initial.{key}[{link_text}]", where)
    return rhat, vhat


def _switching(data, n_graphs, duration, where):
    """The ``switching`` section: a given signal (``times``, ``modes``) or one drawn with a
    dwell time; None for a single graph."""
    from .switching import SwitchingSignal, generate_switching

    if "switching" not in data:
        if n_graphs > 1:
            raise ScenarioError(f"{where}several graphs need a 'switching' section")
        return None
    if n_graphs < 2:
        raise ScenarioError(f"{where}switching needs at least two graphs ('graphs')")
    sw = _section(data, "switching", where, {"times", "modes", "dwell", "average_dwell",
                                             "chatter", "seed"})
    if "times" in sw or "modes" in sw:
        try:
            return SwitchingSignal(sw.get("times"), sw.get("modes"), n_graphs)
        except InputError as exc:
            raise ScenarioError(f"{where}switching: {exc}") from None
    if "dwell" not in sw:
        raise ScenarioError(f"{where}switching: give 'times' and 'modes' or 'dwell'")
    return generate_switching(
        n_graphs, duration, _num(sw["dwell"], "switching.dwell", where),
        average_dwell=(None if sw.get("average_dwell") is None else
                       _num(sw["average_dwell"], "switching.average_dwell", where)),
        chatter=_int(sw.get("chatter", 1), "switching.chatter", where),
        seed=_int(sw.get("seed", 0), "switching.seed", where))


_INITIAL_KEYS = {"seed", "r", "v", "r_hat", "v_hat", "spread", "velocity_spread"}


def _inferred_dimension(lead, init, where):
    """The dimension m when the file does not give ``dimension``: the common length of
    ``leader.r0``, ``leader.v0`` and the rows of ``initial.r`` / ``initial.v`` (1 when none is
    a list).  When they disagree, the error names the key(s) at fault: those whose length
    differs from the most common one (on a tie, every key with its length)."""
    lengths = {}
    for key, value in (("leader.r0", lead.get("r0")), ("leader.v0", lead.get("v0"))):
        if isinstance(value, list):
            lengths[key] = len(value)
    for key in ("r", "v"):
        rows = init.get(key)
        if isinstance(rows, list) and rows and isinstance(rows[0], list):
            lengths[f"initial.{key} rows"] = len(rows[0])
    if not lengths:
        return 1
    counts = {}
    for n in lengths.values():
        counts[n] = counts.get(n, 0) + 1
    if len(counts) == 1:
        return next(iter(counts))
    best = max(counts.values())
    common = [n for n, c in counts.items() if c == best]

    def has(n):
        return f"{n} component{'' if n == 1 else 's'}"

    if len(common) == 1:
        m = common[0]
        agree = [key for key, n in lengths.items() if n == m]
        wrong = "; ".join(f"{key} has {has(n)}" for key, n in lengths.items() if n != m)
        raise ScenarioError(f"{where}{wrong}, but {', '.join(agree)} "
                            f"{'has' if len(agree) == 1 else 'have'} {has(m)} (the dimension m "
                            "is inferred from these vectors; make them agree or set "
                            "'dimension')")
    first, *rest = lengths.items()
    raise ScenarioError(f"{where}{first[0]} has {has(first[1])} but "
                        + ", ".join(f"{key} has {has(n)}" for key, n in rest)
                        + " (the dimension m is inferred from these vectors; make them agree "
                        "or set 'dimension')")


def _section(data, key, where, allowed, required=False):
    value = data.get(key)
    if value is None:
        if required:
            raise ScenarioError(f"{where}missing section '{key}'")
        return {}
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}'{key}' must be a mapping")
    _refuse_unknown(value, allowed, where, f"{key}: ")
    return value


def _num(value, name, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}{name} must be a number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ScenarioError(f"{where}{name} must be finite, got {value!r}")
    return value


def _int(value, name, where):
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{where}{name} must be an integer, got {value!r}")
    return int(value)


def _vec(value, m, name, where):
    if not isinstance(value, (list, tuple)):
        value = [value]
    if len(value) != m:
        raise ScenarioError(f"{where}{name} must have {m} component{'s' if m > 1 else ''}, got "
                            f"{len(value)}")
    return np.array([_num(x, name, where) for x in value])


def _matrix(value, N, m, name, where):
    if not isinstance(value, list) or len(value) != N:
        raise ScenarioError(f"{where}{name} must have one row per follower ({N} rows)")
    rows = []
    for i, row in enumerate(value):
        rows.append(_vec(row, m, f"{name}[{i + 1}]", where))
    return np.array(rows)


def _link(text, where):
    try:
        i, j = (int(x) for x in str(text).split(","))
    except ValueError:
        raise ScenarioError(f"{where}a link is written 'i,j', got {text!r}") from None
    return (i, j)


def _leader_input(spec, m, where):
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ScenarioError(f"{where}leader.input must be a mapping with a 'kind'")
    kind = spec["kind"]
    allowed = {"zero": {"kind"}, "constant": {"kind", "value"},
               "sinusoid": {"kind", "amplitude", "frequency", "phase"}}
    if kind not in allowed:
        raise ScenarioError(f"{where}leader.input: unknown kind {kind!r} (valid: constant, "
                            "sinusoid, zero)")
    unknown = sorted(set(spec) - allowed[kind])
    if unknown:
        raise ScenarioError(f"{where}leader.input: unknown key {unknown[0]!r} for kind {kind!r}")
    try:
        if kind == "zero":
            return LeaderInput.zero()
        if kind == "constant":
            return LeaderInput.constant(_vec(spec.get("value", [0.0] * m), m,
                                             "leader.input.value", where))
        amp = spec.get("amplitude", 0.0)
        amp = _vec(amp, m, "leader.input.amplitude", where) if isinstance(amp, list) else \
            np.full(m, _num(amp, "leader.input.amplitude", where))
        return LeaderInput.sinusoid(amp, _num(spec.get("frequency", 1.0),
                                              "leader.input.frequency", where),
                                    _num(spec.get("phase", 0.0), "leader.input.phase", where))
    except ScenarioError as exc:
        raise ScenarioError(f"{where}{exc}") from None


def _formation(spec, N, m, where):
    if spec is None:
        return Formation.none()
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ScenarioError(f"{where}formation must be a mapping with a 'kind'")
    kind = spec["kind"]
    if kind == "none":
        return Formation.none()
    if kind == "constant":
        return Formation.constant(_matrix(spec.get("offsets"), N, m, "formation.offsets", where))
    if kind == "circular":
        phases = spec.get("phases")
        phases = (2 * np.pi * np.arange(N) / N if phases is None else
                  np.array([_num(x, "formation.phases", where) for x in phases]))
        return Formation.circular(_num(spec.get("radius", 1.0), "formation.radius", where),
                                  _num(spec.get("rate", 0.1), "formation.rate", where), phases)
    raise ScenarioError(f"{where}formation: unknown kind {kind!r} (valid: circular, constant, "
                        "none)")


def _collision(spec, where):
    """The ``collision`` section as :class:`~sim_validate.collision.CollisionSettings`."""
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}'collision' must be a mapping")
    allowed = {"R", "r", "repulsion", "force"}
    unknown = sorted(set(spec) - allowed, key=str)
    if unknown:
        raise ScenarioError(f"{where}collision: unknown key{'s' if len(unknown) > 1 else ''} "
                            f"{', '.join(map(repr, unknown))} "
                            f"(allowed: {', '.join(sorted(allowed))})")
    for key in ("R", "r"):
        if key not in spec:
            raise ScenarioError(f"{where}collision: missing '{key}'")
    R = _num(spec["R"], "collision.R", where)
    r = _num(spec["r"], "collision.r", where)
    flags = {}
    for key, default in (("repulsion", True), ("force", False)):
        value = spec.get(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(f"{where}collision.{key} must be true or false, got {value!r}")
        flags[key] = value
    try:
        return CollisionSettings(R, r, **flags)
    except ScenarioError as exc:
        raise ScenarioError(f"{where}collision: {exc}") from None


def problem_scale(sc: Scenario) -> float:
    """A magnitude of the problem (initial states and the leader's reach over the run)."""
    values = [1.0, float(np.abs(sc.r_init).max()), float(np.abs(sc.v_init).max()),
              float(np.abs(sc.leader_r0).max() + np.abs(sc.leader_v0).max() * sc.duration
                    + sc.leader_input.delta0 * sc.duration**2)]
    if sc.formation.active:
        fr, fv = sc.formation.offsets(0.0, sc.N, sc.m)
        values += [float(np.abs(fr).max()), float(np.abs(fv).max())]
    return max(values)
