"""Command-line interface ``sim-validate`` (a thin layer over :mod:`sim_validate`).

``sim-validate run SCENARIO [--seed N] [--out DIR] [--json] [--trajectory FILE.csv] [--quiet]``
    Simulate a scenario (a file or an embedded scenario's name), write the figures,
    ``summary.json``, ``timing.json`` and ``manifest.json`` into DIR (default
    ``sim-out/NAME``) and print the summary.
``sim-validate validate GRAPH --theta T --lambda L --cbar C [--tau-M S] [--runs N] ...``
    (further options ``[--jobs N] [--scheduler ADDRESS] [--out DIR | --resume DIR] [--quiet]``)
    Many seeded runs with random schedules and initial states; convergence statistics, set
    beside two different certificates: ``certificate``, the verdict of the certificate engine
    (:func:`synth.certify.network.certify_network`, sampled-data LMIs, with its certified decay rate
    compared with the worst measured one), and ``theorem24_region``, whether the gains satisfy
    (2.20)-(2.22) of Theorem 24 (only then is (2.23) checked on every run).  τ_m and τ_M
    default to the embedded example's (:func:`synth.examples.resolve_sampling`).  Exits 3
    when a run fails, when the measured decay contradicts the certified rate, or when (2.23)
    is violated inside the region.  The JSON holds no timing (a seeded validation prints the
    same bytes whatever ``--jobs``); SIGINT / SIGTERM stop the worker processes and exit
    130 / 143 with nothing printed on stdout.  The runs are the tasks of a campaign
    (:mod:`synth.campaign`): ``--jobs 1`` runs them here, more start a local Dask cluster
    (loopback only, stopped at the end), ``--scheduler ADDRESS`` uses an existing one;
    ``--out DIR`` streams one row per run to disk as it finishes and ``--resume DIR``
    continues an interrupted validation.
``sim-validate examples [NAME]``
    List the embedded scenarios, or print one.

Exit status: 0 on success, 2 for bad input (one line on stderr), 3 when the runs of ``validate``
do not all pass or a run diverges, 1 for an unexpected internal error.  For a scenario with a
``collision`` section and the repulsion (3.15) on, ``run`` also exits with 3 when the agents come
within ``2r`` (the achieved minimum distance, or its certified lower bound, is ``<= 2r``); without
repulsion the distances are reported only.  A run forced past Assumption 40 exits 0 but is flagged
(``"assumption_40": {"holds": false, ...}`` and a warning line).

The unicycle scenarios of Chapter 4 (``thesis-sec-4.*``, :mod:`sim_validate.robots.examples`)
run through the same ``run`` command (nonlinear, RK4; ``--method`` does not apply).  With
repulsion, ``run`` also simulates the scenario without repulsion and with the other repulsion
mode on the same schedule and reports the path deviation of each (``--no-compare`` skips
them), and exits with 3 unless the lower bound of the distance between samples is above ``2r``.

Outputs of ``run``
------------------
Every file is written to a temporary file beside its destination, and the temporary files
replace the destinations only once all of them are complete, ``summary.json`` and
``manifest.json`` last (:func:`synth.fileio.atomic_open`).  An error, Ctrl-C (exit 130) or
SIGTERM (exit 143) leaves the old files (or none) and no temporary file, so a summary never
claims a run that did not finish; a destination that cannot be written is bad input (exit 2,
one line naming the file).

``manifest.json`` lists the files of the run (path relative to DIR, size, SHA-256), the
scenario and the options.  A re-run into the same DIR removes the files that the previous
manifest lists and the new run did not write (``--no-plots`` after a run with plots removes
the old figures), but only files inside DIR and unchanged since that run (same size and
SHA-256); anything else in DIR is left alone.  A DIR that holds files named like outputs
(``summary.json``, the figures) but no manifest is refused (exit 2): their origin is unknown.

Wall-clock times go to ``timing.json`` (listed in the manifest as ``"deterministic": false``,
without a hash) and, on a terminal, to stderr; they are in no other output, so for a seeded
scenario ``summary.json``, the trajectory CSV, ``manifest.json`` and ``--json`` are byte for
byte identical between identical runs.  Progress (simulate, plots, write) is drawn on stderr
only when it is a terminal and ``--quiet`` is not given.
"""

import argparse
import contextlib
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from synth import __version__
from synth.certify.network import NETWORK_METHODS
from synth.cliutil import (
    Parser,
    add_campaign_options,
    add_quiet,
    campaign_folder,
    finite_float,
    nonnegative_int,
    positive_float,
    positive_int,
    run_main,
)
from synth.exceptions import InputError
from synth.fileio import TEMP_PREFIX, atomic_open, dumps_json
from synth.progress import progress_for

from .exceptions import SimulationError

__all__ = ["get_parser", "main"]

#: Exit status when a simulation diverges or validation runs fail.
EXIT_FAILED = 3


_Parser = Parser
_finite = finite_float
_positive = positive_float
_count = positive_int
_seed = nonnegative_int


def get_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sim-validate", description="Exact closed-loop simulation of "
                     "observer-based leader-following consensus under asynchronous sampling.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    run = sub.add_parser("run", help="simulate one scenario")
    run.add_argument("scenario", metavar="SCENARIO", help="scenario file or embedded name")
    run.add_argument("--seed", type=_seed, help="override the sampling seed and, for random "
                     "initial states, the initial-state seed")
    run.add_argument("--out", metavar="DIR", help="output folder (default sim-out/NAME); a "
                     "re-run removes the outputs its manifest.json lists and the run did not "
                     "write again")
    run.add_argument("--no-plots", action="store_true", help="write no figures")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.add_argument("--trajectory", metavar="FILE.csv",
                     help="write t,agent,r1..rm,v1..vm at the output instants")
    run.add_argument("--method", choices=("exact", "ode"), default=None,
                     help="exact propagation (default) or the solve_ivp reference (not for "
                     "the robot scenarios of Chapter 4, which are nonlinear)")
    run.add_argument("--duration", type=_positive, metavar="S",
                     help="override the simulated time (s)")
    run.add_argument("--no-compare", action="store_true",
                     help="robot scenarios with repulsion: skip the runs without repulsion "
                     "and with the other repulsion mode (path-deviation comparison)")
    add_quiet(run)
    run.set_defaults(handler=_cmd_run)

    val = sub.add_parser("validate", help="many seeded runs of one configuration")
    val.add_argument("graph", metavar="GRAPH", nargs="+",
                     help="graph file or embedded example; a set name or several graphs: a "
                     "switching set, checked against its certificate (synth certify SET)")
    val.add_argument("--theta", type=_positive, required=True)
    val.add_argument("--lambda", dest="lam", type=_positive, required=True)
    val.add_argument("--cbar", type=_positive, required=True)
    val.add_argument("--tau-M", dest="tau_M", type=_positive, default=None,
                     help="maximum sampling interval (s; default: the embedded example's)")
    val.add_argument("--tau-m", dest="tau_m", type=_finite, default=None,
                     help="minimum sampling interval (s; default: the embedded example's, "
                     "else 0)")
    val.add_argument("--runs", type=_count, default=100)
    val.add_argument("--duration", type=_positive, default=None, metavar="S",
                     help="seconds per run (default 20, lengthened to five time constants of "
                     "a slow certified decay rate, at most 600)")
    val.add_argument("--output-dt", type=_positive, default=0.05)
    val.add_argument("--seed", type=_seed, default=0)
    val.add_argument("--v0", type=_finite, default=0.0, help="leader velocity (m = 1)")
    val.add_argument("--tolerance", type=_positive, default=None,
                     help="pass when final error <= tolerance x max error (default 1e-3, or "
                     "the fall a slow certified decay rate implies over the run)")
    add_campaign_options(val, "runs", "report.json and the summary figure (summary.png, .svg)")
    val.add_argument("--no-bound", action="store_true",
                     help="skip the Theorem 24 region and the (2.23) check")
    val.add_argument("--no-certificate", action="store_true",
                     help="skip the certificate engine (sampled-data LMI) and its decay rate")
    val.add_argument("--method", choices=NETWORK_METHODS, default="auto",
                     help="method of the certificate engine (default auto, as synth certify)")
    val.add_argument("--average-dwell", dest="average_dwell", type=_positive, default=None,
                     metavar="S", help="switching set: average dwell time of the generated "
                     "switching signals (default 1.05 x the certified threshold)")
    val.add_argument("--chatter", type=_count, default=2, metavar="N0",
                     help="switching set: chatter bound N0 of the signals (default 2)")
    val.add_argument("--alpha", type=_positive, default=None, metavar="RATE",
                     help="switching set: certify at this rate between switchings (default: "
                     "the rate search of synth certify)")
    val.add_argument("--json", action="store_true")
    add_quiet(val)
    val.set_defaults(handler=_cmd_validate)

    ex = sub.add_parser("examples", help="list the embedded scenarios, or print one")
    ex.add_argument("name", nargs="?")
    ex.add_argument("--json", action="store_true")
    ex.set_defaults(handler=_cmd_examples)
    return parser


def _bound_check(sc, result):
    """The (2.23) check for a fixed-topology run (None for switching)."""
    if len(sc.networks) > 1:
        return {"applies": False, "reason": "switching topology: (2.23) is the fixed-topology "
                "bound of Theorem 24"}
    if result.diverged:
        return {"applies": False, "reason": "the run diverged"}
    from synth.theorem24 import theorem24

    from .lyapunov import bound_2_23

    thm = theorem24(sc.network, sc.tau_M, tau_m=sc.tau_m, delta0=sc.delta0, dimension=sc.m)
    check = bound_2_23(result, thm).as_dict()
    if not check["applies"]:
        check["reason"] = ("the gains are outside the region Theorem 24 certifies "
                           f"(theta_max = {thm.values['theta_max']:.3g}); evaluated for "
                           "falsification only")
    return check


def _cmd_run(args, out):
    from .examples import resolve_scenario, scenario_names
    from .robots.examples import robot_scenario_names
    from .simulate import simulate

    if args.scenario in robot_scenario_names() and args.scenario not in scenario_names():
        return _cmd_run_robots(args, out)
    if args.no_compare:
        raise InputError("--no-compare applies to the robot scenarios of Chapter 4 only")
    sc = resolve_scenario(args.scenario, seed=args.seed)
    if args.duration is not None:
        sc = _with_duration(sc, args.duration)
    out_dir = Path(args.out) if args.out else Path("sim-out") / sc.name
    previous = _check_destinations(out_dir, args.trajectory)
    timing = {}
    with progress_for(args, "sim-validate run", total=3 if args.no_plots else 4,
                      unit="phase") as progress:
        progress.status("simulate")
        start = time.perf_counter()
        result = simulate(sc, method=args.method or "exact")
        timing["simulate"] = time.perf_counter() - start
        progress.update(1, status="bound (2.23)")
        start = time.perf_counter()
        run_summary = result.summary()
        run_summary.pop("seconds", None)  # timings go to timing.json only
        summary = {"scenario": sc.name, "graph": [n.name for n in sc.networks],
                   "gains": sc.gains.as_dict(), "tau_m": sc.tau_m, "tau_M": sc.tau_M,
                   "seed": sc.seed, "leader_input": sc.leader_input.describe(),
                   "delta0": sc.delta0, "formation": sc.formation.describe(),
                   "packet_loss": sc.packet_loss, **run_summary}
        summary["bound_2_23"] = _bound_check(sc, result)
        collision = result.extra.get("collision")
        if collision is not None:
            summary.update({key: result.extra[key] for key in
                            ("min_distance", "min_distance_pair", "min_distance_time",
                             "min_distance_lower_bound")})
            a40 = collision["assumption_40"] or {}
            summary["assumption_40"] = {"holds": a40.get("holds"), "pair": a40.get("pair"),
                                        "distance": a40.get("distance"),
                                        "message": a40.get("message")}
            summary["collision"] = collision
        timing["bound_2_23"] = time.perf_counter() - start
        if collision is not None:
            from .checks.tube import collision_tube

            progress.status("collision tube certificate")
            start = time.perf_counter()
            summary["collision_tube"] = collision_tube(sc).as_dict()
            timing["collision_tube"] = time.perf_counter() - start
        progress.update(1)
        if args.no_plots:
            plots = None
        else:
            from .plots import write_all

            def plots(folder):
                return write_all(result, folder)
        summary["written"] = _write_outputs(out_dir, previous, args, summary, plots,
                                            result.write_trajectory_csv, timing, progress)
    _report_timing(progress, timing)
    if args.json:
        out.write(dumps_json(summary) + "\n")
    else:
        out.write(_format_summary(summary))
    return EXIT_FAILED if result.diverged or _collided(collision) else 0


def _with_duration(sc, duration):
    """``sc`` with the ``--duration`` override (validated again, the option named)."""
    from .exceptions import ScenarioError

    try:
        return sc.with_changes(duration=duration)
    except ScenarioError as exc:
        raise ScenarioError(f"--duration {duration:g}: {exc}") from None


#: The manifest each ``run`` writes into its output folder (see the module docstring).
MANIFEST = "manifest.json"
#: The wall-clock times of a run: the one output that differs between identical runs.
TIMING = "timing.json"
#: ``tool`` of a manifest.
_MANIFEST_TOOL = "sim-validate run"
#: Figures of the robot scenarios (:func:`sim_validate.plots.write_robot_plots`).
_ROBOT_FIGURES = ("plane.png", "formation_errors.png", "distances.png")


def _output_names():
    """The names ``run`` writes into its folder (a trajectory put there aside)."""
    from .plots import FILE_NAMES

    return {"summary.json", MANIFEST, TIMING, *FILE_NAMES.values(), *_ROBOT_FIGURES}


def _check_destinations(out_dir, trajectory):
    """Refuse, before simulating, outputs that cannot be written; return the previous manifest.

    Raises :class:`InputError` when ``out_dir`` is a file, holds output-like files without a
    manifest (their origin is unknown, so stale ones could not be removed) or an unreadable
    manifest, or when the trajectory's folder does not exist (``out_dir`` itself is created).
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: --out must be a folder, not a file")
    previous = _previous_manifest(out_dir)
    if trajectory:
        path = Path(trajectory)
        folder = path.parent
        if path.is_dir():
            raise InputError(f"{path}: cannot write the trajectory: it is a folder")
        if not folder.is_dir() and folder.resolve() != out_dir.resolve():
            raise InputError(f"{path}: cannot write the trajectory: no folder {folder}")
        if folder.resolve() == out_dir.resolve() and path.name in _output_names():
            raise InputError(f"{path}: --trajectory would overwrite the run's own {path.name}")
    return previous


def _previous_manifest(out_dir):
    """The manifest of the run that last wrote ``out_dir`` (None when it has none)."""
    path = out_dir / MANIFEST
    if not out_dir.is_dir():
        return None
    if not path.exists():
        found = sorted(name for name in _output_names() if (out_dir / name).exists())
        if found:
            raise InputError(f"{out_dir}: holds {', '.join(found)} but no {MANIFEST}, so the "
                             "outputs of an earlier run cannot be told apart from other files: "
                             "remove them or choose another --out")
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError(f"{path}: cannot read the manifest of the previous run: {exc}") \
            from None
    if not (isinstance(data, dict) and data.get("tool") == _MANIFEST_TOOL
            and isinstance(data.get("files"), list)):
        raise InputError(f"{path}: not a manifest written by {_MANIFEST_TOOL}: remove it or "
                         "choose another --out")
    return data


class _Digest:
    """A write-only wrapper of an open file that counts and hashes what is written."""

    def __init__(self, fh):
        self._fh = fh
        self.sha256 = hashlib.sha256()
        self.size = 0

    def write(self, data):
        raw = data.encode("utf-8") if isinstance(data, str) else bytes(data)
        self.sha256.update(raw)
        self.size += len(raw)
        return self._fh.write(data)


def _relative(path, out_dir):
    """``path`` relative to ``out_dir``, POSIX form (``../x.csv`` outside it)."""
    return Path(os.path.relpath(Path(path).resolve(), out_dir.resolve())).as_posix()


def _inside(rel):
    """True when a manifest path names a file inside the output folder."""
    return not os.path.isabs(rel) and ".." not in Path(rel).parts and rel != MANIFEST


def _sha256_of(path):
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _manifest_options(args):
    """The options of ``run`` that decide its outputs (for the manifest)."""
    return {"scenario": args.scenario, "seed": args.seed, "duration": args.duration,
            "method": args.method, "plots": not args.no_plots,
            "compare": not args.no_compare, "trajectory": args.trajectory, "out": args.out}


def _json_text(obj, what):
    """``dumps_json(obj)``; a NaN or infinity is a bug, reported with where it is."""
    try:
        return dumps_json(obj) + "\n"
    except ValueError:
        raise SimulationError(f"{what} holds a non-finite number at "
                              f"{', '.join(_non_finite_keys(obj)) or '?'}") from None


def _non_finite_keys(obj, prefix=""):
    if isinstance(obj, float):
        return [] if obj == obj and abs(obj) != float("inf") else [prefix or "(top)"]
    if isinstance(obj, dict):
        return [k for key, v in obj.items() for k in _non_finite_keys(v, f"{prefix}.{key}"
                                                                       if prefix else str(key))]
    if isinstance(obj, (list, tuple)):
        return [k for i, v in enumerate(obj) for k in _non_finite_keys(v, f"{prefix}[{i}]")]
    return []


def _write_outputs(out_dir, previous, args, summary, write_plots, write_trajectory, timing,
                   progress):
    """Write every file of one run; return their paths (see "Outputs of run" above).

    ``write_plots(folder)`` draws the figures into a folder and returns their paths (None: no
    figures); ``write_trajectory(file)`` writes the trajectory CSV into an open text file.
    The figures are drawn into a temporary folder inside ``out_dir``; then every file is
    written to a temporary file beside its destination, and the temporary files replace the
    destinations when all are complete (an :class:`contextlib.ExitStack` of
    :func:`~synth.fileio.atomic_open`, unwound in reverse: figures, trajectory,
    ``timing.json``, ``summary.json``, ``manifest.json`` last).  Any failure removes every
    temporary file.  Last, the files the previous manifest lists that this run did not write
    are removed (inside ``out_dir`` and unchanged only).
    """
    summary_text = _json_text(summary, "summary.json")
    current = out_dir
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        figures = []
        if write_plots is not None:
            progress.status("plots")
            start = time.perf_counter()
            stage = Path(tempfile.mkdtemp(prefix=f"{TEMP_PREFIX}figures-", dir=out_dir))
            try:
                current = stage
                figures = [(Path(p).name, Path(p).read_bytes()) for p in write_plots(stage)]
            finally:
                shutil.rmtree(stage, ignore_errors=True)
            timing["plots"] = time.perf_counter() - start
            progress.update(1)
        progress.status("write")
        timing["total"] = sum(timing.values())
        timing_text = _json_text({"scenario": summary["scenario"], "seconds": timing},
                                 TIMING)
        entries = []
        with contextlib.ExitStack() as stack:
            def stage_file(path, binary=False):
                nonlocal current
                current = path
                mode = {"mode": "wb"} if binary else {"mode": "w", "newline": ""}
                return stack.enter_context(atomic_open(path, **mode))

            def record(path, digest):
                entries.append({"path": _relative(path, out_dir), "bytes": digest.size,
                                "sha256": digest.sha256.hexdigest()})

            manifest_fh = stage_file(out_dir / MANIFEST)  # entered first: replaced last
            summary_fh = _Digest(stage_file(out_dir / "summary.json"))
            summary_fh.write(summary_text)
            record(out_dir / "summary.json", summary_fh)
            timing_fh = stage_file(out_dir / TIMING)
            timing_fh.write(timing_text)
            if args.trajectory:
                fh = _Digest(stage_file(Path(args.trajectory)))
                write_trajectory(fh)
                record(args.trajectory, fh)
            for name, data in figures:
                fh = _Digest(stage_file(out_dir / name, binary=True))
                fh.write(data)
                record(out_dir / name, fh)
            entries.append({"path": TIMING, "deterministic": False})
            manifest = {"tool": _MANIFEST_TOOL, "version": __version__,
                        "scenario": summary["scenario"], "options": _manifest_options(args),
                        "files": entries}
            current = out_dir / MANIFEST
            manifest_fh.write(_json_text(manifest, MANIFEST))
    except OSError as exc:
        raise InputError(f"{current}: cannot write: {exc.strerror or exc}") from None
    _remove_stale(out_dir, previous, {e["path"] for e in entries})
    progress.update(1)
    written = [str(out_dir / name) for name, _ in figures] + [str(out_dir / "summary.json")]
    if args.trajectory:
        written.append(args.trajectory)
    return written + [str(out_dir / TIMING), str(out_dir / MANIFEST)]


def _remove_stale(out_dir, previous, current):
    """Remove the files the previous manifest lists and this run did not write, when they are
    inside ``out_dir`` and unchanged since (size and SHA-256); warn about the others."""
    for entry in (previous or {}).get("files", []):
        rel = entry.get("path") if isinstance(entry, dict) else None
        if not isinstance(rel, str) or rel in current or not _inside(rel):
            continue
        path = out_dir / rel
        if not path.is_file():
            continue
        try:
            if entry.get("deterministic", True) and (
                    path.stat().st_size != entry.get("bytes")
                    or _sha256_of(path) != entry.get("sha256")):
                print(f"sim-validate run: warning: kept {path}: changed since the run that "
                      "wrote it", file=sys.stderr)
                continue
            path.unlink()
        except OSError as exc:
            print(f"sim-validate run: warning: cannot remove the stale output {path}: "
                  f"{exc.strerror or exc}", file=sys.stderr)


def _report_timing(progress, timing):
    """On a terminal (progress drawn), the wall-clock times on stderr."""
    if progress.enabled:
        parts = ", ".join(f"{key} {value:.3f} s" for key, value in timing.items())
        print(f"sim-validate run: {parts}", file=sys.stderr)


#: Relative slack of the speed and turn-rate limit checks (the saturation is exact up to
#: rounding of the integrator's arithmetic).
_LIMIT_RTOL = 1e-9


def _cmd_run_robots(args, out):
    """``run`` for the unicycle scenarios of Chapter 4 (:mod:`sim_validate.robots`)."""
    from .plots import write_robot_plots
    from .robots import compare_collision_modes, extra_path_length, simulate_robots
    from .robots.examples import ROBOT_SCENARIOS, load_robot_scenario

    if args.method is not None:
        raise InputError(f"--method does not apply to {args.scenario}: the robot loop is "
                         "nonlinear and is integrated by RK4 (sim_validate.robots)")
    spec = ROBOT_SCENARIOS[args.scenario]
    overrides = {} if args.duration is None else {"duration": args.duration}
    sc = load_robot_scenario(args.scenario, seed=args.seed, **overrides)
    out_dir = Path(args.out) if args.out else Path("sim-out") / sc.name
    previous = _check_destinations(out_dir, args.trajectory)
    comparison = None
    compare = sc.collision != "none" and not args.no_compare
    timing = {}
    with progress_for(args, "sim-validate run", total=2 if args.no_plots else 3,
                      unit="phase") as progress:
        progress.status("simulate + comparison runs (none, apf, cone)" if compare
                        else "simulate")
        start = time.perf_counter()
        if compare:
            runs = compare_collision_modes(sc, modes=("apf", "cone"))
            result = runs[sc.collision]
            comparison = {}
            for mode, run in runs.items():
                row = {"min_distance": run.closest_approach[0],
                       "min_distance_pair": list(run.closest_approach[1]),
                       "min_distance_lower_bound": run.closest_approach_lower_bound,
                       "final_formation_error": run.final_formation_error,
                       "status": run.status}
                if mode != "none":
                    row["path_deviation"] = float(run.path_deviation[-1].sum())
                    row["extra_path_length"] = float(extra_path_length(run, runs["none"]).sum())
                comparison[mode] = row
        else:
            result = simulate_robots(sc)
        # every run of the batch (the comparison included)
        timing["simulate+comparison" if compare else "simulate"] = time.perf_counter() - start
        progress.update(1)
        run_summary = result.summary()
        run_summary.pop("seconds", None)  # timings go to timing.json only
        summary = {"scenario": sc.name, "description": spec.description, "source": spec.source,
                   "graph": sc.graph.name, "gains": sc.gains.as_dict(), "pid": list(sc.pid),
                   "tau_m": sc.tau_m, "tau_M": sc.tau_M, "seed": sc.seed,
                   "formation": sc.formation.describe(), "collision_mode": sc.collision,
                   "R": sc.R, "r": sc.r, "v_max": sc.v_max, "omega_max": sc.omega_max,
                   **run_summary}
        summary["limits_respected"] = bool(
            result.max_speed <= sc.v_max * (1 + _LIMIT_RTOL)
            and result.max_turn_rate <= sc.omega_max * (1 + _LIMIT_RTOL))
        bound = summary["min_distance_lower_bound"]
        summary["collided"] = bool(summary["min_distance"] <= 2 * sc.r)
        summary["contact_excluded"] = bool(bound is not None and bound > 2 * sc.r)
        if comparison is not None:
            summary["comparison"] = comparison
        plots = None if args.no_plots else (lambda folder: write_robot_plots(result, folder))
        summary["written"] = _write_outputs(out_dir, previous, args, summary, plots,
                                            result.write_trajectory_csv, timing, progress)
    _report_timing(progress, timing)
    if args.json:
        out.write(dumps_json(summary) + "\n")
    else:
        out.write(_format_robot_summary(summary))
    repulsion = sc.collision != "none"
    return EXIT_FAILED if not result.success or (
        repulsion and not summary["contact_excluded"]) else 0


def _format_robot_summary(s):
    from synth.collision import pair_name

    g = s["gains"]
    lines = [f"sim-validate run: {s['scenario']} — {s['description']} ({s['source']})",
             f"  graph {s['graph']}, theta = {_fmt(g['theta'])}, lambda = {_fmt(g['lambda'])}, "
             f"cbar = {_fmt(g['cbar'])}, PID {tuple(s['pid'])}, tau in ({_fmt(s['tau_m'])}, "
             f"{_fmt(s['tau_M'])}) s, seed {s['seed']}, {_fmt(s['duration'])} s",
             f"  formation: {s['formation']}; status: {s['status']}"
             + (f" ({s['message']})" if s["message"] else ""),
             f"  final formation error {s['final_formation_error']:.4g} m; max speed "
             f"{s['max_speed']:.4g} m/s (limit {_fmt(s['v_max'])}), max turn rate "
             f"{s['max_turn_rate']:.4g} rad/s (limit {_fmt(s['omega_max'])})"
             + ("" if s["limits_respected"] else " — LIMIT EXCEEDED")]
    if s["min_distance_pair"] != [0, 0]:
        bound = s["min_distance_lower_bound"]
        if s["collided"]:
            verdict = "COLLISION (within 2r)"
        elif s["contact_excluded"]:
            verdict = f">= {bound:.6g} m between samples: clear of 2r"
        elif bound is None:
            verdict = "no bound between samples"
        else:
            verdict = f">= {bound:.6g} m between samples: contact with 2r NOT excluded"
        lines.append(f"  closest approach {s['min_distance']:.6g} m "
                     f"({pair_name(*s['min_distance_pair'])}) at t = "
                     f"{s['min_distance_time']:.4g} s, {verdict}; 2r = {_fmt(2 * s['r'])} m, "
                     f"R = {_fmt(s['R'])} m, repulsion: {s['collision_mode']}")
    comparison = s.get("comparison")
    if comparison:
        none = comparison["none"]
        lines.append(f"  repulsion vs none (same schedule): without repulsion the closest "
                     f"approach is {none['min_distance']:.4g} m")
        for mode in ("apf", "cone"):
            c = comparison[mode]
            lines.append(f"    {mode:<4} path deviation {c['path_deviation']:.4g} m·s, extra "
                         f"path {c['extra_path_length']:.4g} m, closest {c['min_distance']:.6g}"
                         f" m, final formation error {c['final_formation_error']:.3g} m")
    lines.append(f"  wrote {len(s['written'])} files")
    lines += [f"    {path}" for path in s["written"]]
    return "\n".join(lines) + "\n"


def _collided(collision):
    """With repulsion on: the achieved minimum or its certified bound is within 2r."""
    if collision is None or not collision["repulsion"] or collision["min_distance"] is None:
        return False
    bound = collision["min_distance_lower_bound"]
    return bool(collision["collided"] or (bound is not None
                                          and bound <= collision["contact_distance"]))


def _collision_lines(s):
    c = s.get("collision")
    if c is None:
        return []
    from synth.collision import pair_name

    law = "repulsion (3.15) on" if c["repulsion"] else "no repulsion ((3.7) alone)"
    if s["min_distance"] is None:
        lines = [f"  collision: R = {_fmt(c['R'])} m, r = {_fmt(c['r'])} m, {law}; no distances"]
    else:
        bound = s["min_distance_lower_bound"]
        if bound is None:
            verdict = "not certified"
        elif bound > c["contact_distance"]:
            verdict = f"certified >= {bound:.6g} m > 2r: collision-free"
        else:
            verdict = f"certified >= {bound:.6g} m, not above 2r"
        lines = [f"  collision: R = {_fmt(c['R'])} m, r = {_fmt(c['r'])} m, {law}; minimum "
                 f"distance {s['min_distance']:.6g} m ({pair_name(*s['min_distance_pair'])}) at "
                 f"t = {s['min_distance_time']:.6g} s, {verdict}"
                 + (" — COLLISION (within 2r)" if c["collided"] else "")]
    tube = s.get("collision_tube")
    if tube is not None:
        verdict = (f"every pair at least {tube['min_distance_bound']:.6g} m apart > "
                   f"{_fmt(tube['threshold'])} m: collision-free" if tube["certified"]
                   else f"not certified ({tube['status']})")
        lines.append(f"  certified tube (all t >= 0, without Theorem 42): {verdict}")
    lines.append(f"  {c['theorem_42_line']}")
    a40 = s.get("assumption_40") or {}
    if a40.get("holds") is False:
        lines.append(f"  WARNING: run forced past a violated assumption: {a40['message']}")
    return lines


def _fmt(x):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _format_summary(s):
    lines = [f"sim-validate run: {s['scenario']} ({', '.join(s['graph'])}, {s['followers']} "
             f"followers, m = {s['dimension']}, method {s['method']})",
             f"  gains theta = {_fmt(s['gains']['theta'])}, lambda = "
             f"{_fmt(s['gains']['lambda'])}, cbar = {_fmt(s['gains']['cbar'])}; tau in "
             f"({_fmt(s['tau_m'])}, {_fmt(s['tau_M'])}) s, seed {s['seed']}; {s['samples']} "
             f"samples; leader input {s['leader_input']}; formation {s['formation']}"]
    growth = s.get("growth_rate")
    if s["diverged"]:
        lines.append(f"  DIVERGED at t = {s['diverged_at']:.6g} s"
                     + (f" (growth rate {growth:.4g} 1/s)" if growth is not None else ""))
    lines += [
        f"  final tracking error sum_i ||e_i|| = {_fmt(s['final_tracking_error'])} "
        f"(max {_fmt(s['max_tracking_error'])}); final position error "
        f"{_fmt(s['final_position_error'])}, velocity error {_fmt(s['final_velocity_error'])}",
        f"  estimation error: final {_fmt(s['final_estimation_error'])}, max "
        f"{_fmt(s['max_estimation_error'])}",
    ]
    if s["decay_rate"] is not None:
        lines.append(f"  estimated decay rate {_fmt(s['decay_rate'])} 1/s")
    elif growth is not None and not s["diverged"]:
        lines.append(f"  the error GROWS: growth rate {growth:.4g} 1/s (no decay)")
    elif not s["diverged"]:
        lines.append(f"  decay rate: undefined ({s.get('decay_rate_reason')})")
    lines += _packet_loss_lines(s)
    b = s["bound_2_23"]
    if b.get("worst_ratio") is not None:
        lines.append(f"  bound (2.23): worst observed/claimed = {_fmt(b['worst_ratio'])} at t = "
                     f"{_fmt(b['worst_time'])} s "
                     + ("(certified gains)" if b["applies"] else f"({b['reason']})"))
    else:
        lines.append(f"  bound (2.23): not evaluated ({b.get('reason')})")
    lines += _collision_lines(s)
    lines.append(f"  wrote {len(s.get('written', []))} files")
    for path in s.get("written", []):
        lines.append(f"    {path}")
    return "\n".join(lines) + "\n"


def _packet_loss_lines(s):
    """The packet-loss line: the count of intervals >= tau_M and the earliest ones."""
    if not s.get("packet_loss"):
        return []
    count = s["packet_loss_violations"]
    head = (f"  packet loss p = {_fmt(s['packet_loss'])}: {count} interval"
            f"{'' if count == 1 else 's'} >= tau_M = {_fmt(s['tau_M'])} s without a sample "
            "(Remark 23: the observer's guarantee is lost there)")
    if not count:
        return [f"  packet loss p = {_fmt(s['packet_loss'])}: no interval >= tau_M = "
                f"{_fmt(s['tau_M'])} s without a sample"]
    first = s["packet_loss_violations_first"]
    shown = ", ".join(f"{v['link'][0]}←{v['link'][1]} at t = {v['t']:.4g} s for "
                      f"{v['interval']:.4g} s" for v in first)
    more = f" (and {count - len(first)} more)" if count > len(first) else ""
    return [head, f"    earliest: {shown}{more}"]


def _validate_sampling(args, graphs):
    """(τ_m, τ_M) of ``validate`` by :func:`synth.examples.resolve_sampling`."""
    from synth.examples import resolve_sampling

    if args.tau_m is not None and args.tau_M is not None and not 0 <= args.tau_m < args.tau_M:
        raise InputError(f"tau_m must be in [0, tau_M), got tau_m = {args.tau_m}, "
                         f"tau_M = {args.tau_M}")
    return resolve_sampling(graphs, tau_M=args.tau_M, tau_m=args.tau_m)


def _cmd_validate(args, out):
    from synth.campaign import Engine, probe_scheduler
    from synth.examples import resolve_graphs

    from .model import Gains

    graphs = [g for spec in args.graph for g in resolve_graphs(spec)]
    if len(graphs) != 1:
        return _cmd_validate_switching(args, graphs, out)
    network = graphs[0][0]
    network.check_spanning_tree()
    sampling = _validate_sampling(args, graphs)
    gains = Gains(args.theta, args.lam, args.cbar)
    directory = campaign_folder(args, "validation")
    probe_scheduler(args.scheduler)   # refused in seconds, before the certificate's work
    jobs = min(args.jobs or os.cpu_count() or 1, args.runs)
    # the engine (a local cluster starting in the background) is opened first, so that its
    # start-up overlaps the certificate and the Theorem 24 region
    with Engine(jobs, args.scheduler, preload=("sim_validate.validate",)) as engine:
        return _validate_on(engine, args, network, gains, sampling, directory, out)


def _validate_on(engine, args, network, gains, sampling, directory, out):
    from .validate import (
        DECAY_RTOL,
        certificate_summary,
        decay_consistent,
        theorem24_region,
        validate,
    )

    tau_m, tau_M = sampling.tau_m, sampling.tau_M
    certificate = {"evaluated": False, "reason": "--no-certificate"}
    if not args.no_certificate:
        certificate = {"evaluated": True, **certificate_summary(
            network, gains, tau_M, tau_m, method=args.method, decay=True)}
    region, bound = {"evaluated": False, "reason": "--no-bound"}, None
    if not args.no_bound:
        region, bound = theorem24_region(network, gains, tau_M, tau_m)
        region = {"evaluated": True, **region}
    duration, tolerance, horizon = _horizon(args, certificate)
    with progress_for(args, "sim-validate validate", total=args.runs, unit="run") as progress:
        report = validate(network, gains, tau_M, tau_m, runs=args.runs,
                          duration=duration, output_dt=args.output_dt, seed=args.seed,
                          leader_v0=args.v0, tolerance=tolerance, jobs=args.jobs,
                          bound=bound, progress=progress,
                          cascade_depth=certificate.get("cascade_depth", 1),
                          directory=directory, resume=args.resume is not None, engine=engine)
        timing_on_terminal = progress.enabled
    if timing_on_terminal:  # wall-clock time is in no result: stderr, on a terminal only
        print(f"sim-validate validate: {report.runs} runs in {report.seconds:.1f} s on "
              f"{report.jobs} process{'es' if report.jobs > 1 else ''}", file=sys.stderr)
    d = report.as_dict()
    bound_check = d.pop("bound_2_23")
    if certificate["evaluated"]:
        depth = certificate.get("cascade_depth", 1)
        certificate.update(
            measured_worst_decay_rate=report.worst_adjusted_rate, decay_rtol=DECAY_RTOL,
            decay_consistent=decay_consistent(certificate["decay_rate"],
                                              report.worst_adjusted_rate),
            decay_check="measured worst decay rate >= (1 - decay_rtol) x certified decay "
            "rate (the measured rate is a least-squares estimate over a finite run"
            + ("" if depth == 1 else f", of sum ||e_i|| / (1 + t)^{depth - 1}: the "
               f"certificate is a cascade of depth {depth}") + ")")
    if region["evaluated"]:
        region["bound_2_23"] = bound_check
        if bound_check is None:
            region["bound_2_23_note"] = ("not checked: (2.23) is Theorem 24's claim, made only "
                                         "inside its region")
    d = {"graph": network.name, "gains": gains.as_dict(), "sampling": sampling.as_dict(),
         "tau_m": tau_m, "tau_M": tau_M, "duration": duration, "horizon": horizon,
         "output_dt": args.output_dt, "seed": args.seed, "tolerance": tolerance, **d,
         "certificate": certificate, "theorem24_region": region}
    if directory is not None:
        from .plots import plot_validation_summary

        with atomic_open(Path(directory) / "report.json", "w") as fh:
            fh.write(dumps_json(d) + "\n")
        plot_validation_summary(report.per_run, Path(directory) / "summary.png",
                                certified_rate=certificate.get("decay_rate"))
    if args.json:
        out.write(dumps_json(d) + "\n")
    else:
        out.write(_format_validate(d, sampling))
    failed = (report.passed != report.runs or certificate.get("decay_consistent") is False
              or bool(bound_check and bound_check["violations"]))
    return EXIT_FAILED if failed else 0


#: Run length and pass tolerance of ``validate`` when the options are not given.
DEFAULT_DURATION, DEFAULT_TOLERANCE = 20.0, 1e-3


def _horizon(args, certificate):
    """``(duration, tolerance, source)`` of the runs: the options when given (a given
    ``--duration`` keeps the default tolerance); else the defaults, adapted to a slow certified
    decay rate (:func:`sim_validate.validate.adapted_run`)
    so that a slow certified rate is not judged by a fall it does not claim."""
    from .validate import adapted_run

    duration = DEFAULT_DURATION if args.duration is None else args.duration
    tolerance = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    rate = certificate.get("decay_rate") if certificate.get("certified") else None
    if rate is None or args.duration is not None:  # a given run length is judged as asked
        return duration, tolerance, "options" if args.duration is not None else "default"
    duration, tol = adapted_run(rate, duration, tolerance, certificate.get("cascade_depth", 1))
    tolerance = tolerance if args.tolerance is not None else tol
    changed = (duration, tolerance) != (DEFAULT_DURATION, DEFAULT_TOLERANCE)
    return duration, tolerance, "adapted to the certified rate" if changed else "default"


def _cmd_validate_switching(args, graphs, out):
    """``validate`` on a switching set: the certificate of :mod:`synth.switched`, then seeded
    runs with switching signals of the given average dwell time, each checked against the
    certified envelope (:mod:`sim_validate.checks.switching`)."""
    from synth.switched import certify_switching

    for option, value in (("--scheduler", args.scheduler), ("--out", args.out),
                          ("--resume", args.resume)):
        if value is not None:
            raise InputError(f"{option} applies to one graph; a switching set is validated "
                             "in this process")

    from .checks.switching import validate_switching

    networks = [net for net, _ in graphs]
    sampling = _validate_sampling(args, graphs)
    duration = DEFAULT_DURATION if args.duration is None else args.duration
    with progress_for(args, "sim-validate validate (certificate)", unit="LMI") as progress:
        cert = certify_switching(networks, args.theta, args.lam, args.cbar, sampling.tau_M,
                                 alpha=args.alpha, average_dwell=args.average_dwell,
                                 progress=progress)
    d = {"graphs": cert.names, "gains": cert.gains, "sampling": sampling.as_dict(),
         "duration": duration, "output_dt": args.output_dt, "seed": args.seed,
         "certificate": {k: v for k, v in cert.as_dict().items() if k != "solve_seconds"}}
    if not cert.certified:
        d["validation"] = None
        if args.json:
            out.write(dumps_json(d) + "\n")
        else:
            out.write(f"sim-validate validate: {', '.join(cert.names)}: NOT certified "
                      f"({cert.status}); no runs\n")
        return EXIT_FAILED
    with progress_for(args, "sim-validate validate", total=args.runs, unit="run") as progress:
        report = validate_switching(networks, cert, sampling.tau_M, sampling.tau_m,
                                    runs=args.runs, duration=duration,
                                    average_dwell=args.average_dwell, chatter=args.chatter,
                                    output_dt=args.output_dt, seed=args.seed,
                                    leader_v0=args.v0, progress=progress)
    d["validation"] = report.as_dict()
    if args.json:
        out.write(dumps_json(d) + "\n")
    else:
        rate = ("none (tau_a not above the threshold)" if report.certified_rate is None
                else f"{report.certified_rate:.4g} 1/s")
        measured = ("none" if report.worst_measured_rate is None
                    else f"{report.worst_measured_rate:.4g} 1/s")
        out.write("\n".join([
            f"sim-validate validate: switching set {', '.join(cert.names)}, theta = "
            f"{cert.gains['theta']:g}, lambda = {cert.gains['lambda']:g}, cbar = "
            f"{cert.gains['cbar']:g}",
            f"  sampling: {sampling.describe()}",
            f"  certificate: alpha = {cert.alpha:.4g} 1/s, mu = {cert.mu:.4g}, tau_a* = "
            f"{cert.adt_threshold:.4g} s",
            f"  switching signals: tau_a = {report.average_dwell:.4g} s, N0 = {report.chatter}, "
            f"dwell {report.dwell:.4g} s; {report.switchings} switchings in {report.runs} runs",
            f"  {report.passed}/{report.runs} runs inside the certified envelope (worst "
            f"lambda_min(P) ||xi||^2 / bound = {report.worst_ratio:.3g} <= 1)",
            f"  certified decay rate at this tau_a: {rate}; measured worst decay rate of "
            f"sum ||e_i||: {measured}"]) + "\n")
    failed = report.passed != report.runs or report.decay_consistent is False
    return EXIT_FAILED if failed else 0


def _format_validate(d, sampling):
    """The human-readable report of ``validate`` (the same facts as its JSON)."""
    g = d["gains"]
    lines = [f"sim-validate validate: {d['graph']}, theta = {g['theta']:g}, lambda = "
             f"{g['lambda']:g}, cbar = {g['cbar']:g}",
             f"  sampling: {sampling.describe()}",
             f"  {d['passed']}/{d['runs']} runs passed (final error <= {d['tolerance']:g} x "
             f"max, {d['duration']:g} s each, seed {d['seed']})"]
    if d["worst_decay_rate"] is None:
        rates = f"measured decay rate: none ({d['decay_rate_note']})"
    else:
        rates = (f"measured decay rate: worst {d['worst_decay_rate']:.4g} 1/s, median "
                 f"{d['median_decay_rate']:.4g} 1/s")
    lines.append(f"  worst final error {_fmt(d['worst_final_error'])}; {rates}")
    c = d["certificate"]
    if not c["evaluated"]:
        lines.append(f"  certificate engine: not evaluated ({c['reason']})")
    elif not c["certified"]:
        lines.append(f"  certificate engine ({c['engine']}, {c['method']}): NOT certified "
                     f"({c['status']})")
    else:
        line = (f"  certificate engine ({c['engine']}, {c['method']}): certified, margin "
                f"{_fmt(c['margin'])}")
        if c["decay_rate"] is not None:
            line += f"; certified decay rate {c['decay_rate']:.4g} 1/s for every schedule"
            if c["decay_consistent"] is None:
                line += "; no measured rate to compare"
            else:
                verdict = "consistent" if c["decay_consistent"] else "INCONSISTENT"
                op = ">=" if c["decay_consistent"] else "<"
                line += (f"; measured worst {c['measured_worst_decay_rate']:.4g} 1/s {op} "
                         f"(1 - {c['decay_rtol']:g}) x certified: {verdict}")
        lines.append(line)
    r = d["theorem24_region"]
    if not r["evaluated"]:
        lines.append(f"  Theorem 24 region (2.20)-(2.22): not evaluated ({r['reason']})")
    elif "reason" in r:
        lines.append(f"  Theorem 24 region (2.20)-(2.22): outside ({r['reason']}); (2.23) not "
                     "checked")
    else:
        where = (f"theta_max = {_fmt(r['theta_max'])}, lambda_max = {_fmt(r['lambda_max'])}, "
                 f"cbar_min = {_fmt(r['cbar_min'])} at cbar = {_fmt(r['cbar'])}")
        b = r["bound_2_23"]
        if r["inside"]:
            lines.append(f"  Theorem 24 region (2.20)-(2.22): inside ({where}); bound (2.23): "
                         f"worst observed/claimed {_fmt(b['worst_ratio'])}, "
                         f"{b['violations']} violations")
        else:
            lines.append(f"  Theorem 24 region (2.20)-(2.22): outside ({where}); Theorem 24 "
                         "claims nothing here, so (2.23) is not checked")
    lines += [f"  failed: run {f['run']} (sampling seed {f['sampling_seed']}, initial seed "
              f"{f['initial_seed']}), final error {_fmt(f['final_error'])}"
              for f in d["failures"][:10]]
    return "\n".join(lines) + "\n"


def _cmd_examples(args, out):
    from .examples import load_example_scenario, scenario_names, scenario_text
    from .robots.examples import ROBOT_SCENARIOS, robot_scenario_text

    if args.name in ROBOT_SCENARIOS and args.name not in scenario_names():
        out.write(robot_scenario_text(args.name))
        return 0
    if args.name:
        out.write(scenario_text(args.name))
        return 0
    rows = []
    for name in scenario_names():
        sc = load_example_scenario(name)
        rows.append({"name": name, "description": sc.description,
                     "figures": sc.thesis.get("figures"), "graph": [n.name for n in sc.networks],
                     "kind": "double integrators"})
    for name, spec in ROBOT_SCENARIOS.items():
        rows.append({"name": name, "description": f"{spec.description} ({spec.source})",
                     "figures": spec.source, "graph": [spec.build().graph.name],
                     "kind": "unicycle robots"})
    if args.json:
        out.write(dumps_json(rows) + "\n")
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        out.write(f"{r['name']:<{width}}  {r['description']}\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sim-validate`` and return the exit status."""
    args = get_parser().parse_args(argv)
    return run_main("sim-validate", args.handler, args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
