"""Command-line interface ``sim-validate`` (a thin layer over :mod:`sim_validate`).

``sim-validate run SCENARIO [--seed N] [--out DIR] [--json] [--trajectory FILE.csv]``
    Simulate a scenario (a file or an embedded scenario's name), write the figures and
    ``summary.json`` into DIR (default ``sim-out/NAME``) and print the summary.
``sim-validate validate GRAPH --theta T --lambda L --cbar C --tau-M S [--runs N]``
    Many seeded runs with random schedules and initial states; convergence statistics.
``sim-validate examples [NAME]``
    List the embedded scenarios, or print one.

Exit status: 0 on success, 2 for bad input (one line on stderr), 3 when the runs of ``validate``
do not all pass or a run diverges, 1 for an unexpected internal error.  For a scenario with a
``collision`` section and the repulsion (3.15) on, ``run`` also exits with 3 when the agents come
within ``2r`` (the achieved minimum distance, or its certified lower bound, is ``<= 2r``); without
repulsion the distances are reported only.  A run forced past Assumption 40 exits 0 but is flagged
(``"assumption_40": {"holds": false, ...}`` and a warning line).

The unicycle scenarios of Chapter 4 (``thesis-sec-4.*``, :mod:`sim_validate.robot_scenarios`)
run through the same ``run`` command (nonlinear, RK4; ``--method`` does not apply).  With
repulsion, ``run`` also simulates the scenario without repulsion and with the other repulsion
mode on the same schedule and reports the path deviation of each (``--no-compare`` skips
them), and exits with 3 unless the lower bound of the distance between samples is above ``2r``.
"""

import json
import sys
import time
from pathlib import Path

from synth.cliutil import (
    Parser,
    finite_float,
    nonnegative_int,
    positive_float,
    positive_int,
    run_main,
)
from synth.exceptions import InputError

__all__ = ["get_parser", "main"]

#: Exit status when a simulation diverges or validation runs fail.
EXIT_FAILED = 3


_Parser = Parser
_finite = finite_float
_positive = positive_float
_count = positive_int
_seed = nonnegative_int


def get_parser():
    parser = _Parser(prog="sim-validate", description="Exact closed-loop simulation of "
                     "observer-based leader-following consensus under asynchronous sampling.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True
    run = sub.add_parser("run", help="simulate one scenario")
    run.add_argument("scenario", metavar="SCENARIO", help="scenario file or embedded name")
    run.add_argument("--seed", type=_seed, help="override the sampling seed and, for random "
                     "initial states, the initial-state seed")
    run.add_argument("--out", metavar="DIR", help="output folder (default sim-out/NAME)")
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
    run.set_defaults(handler=_cmd_run)

    val = sub.add_parser("validate", help="many seeded runs of one configuration")
    val.add_argument("graph", metavar="GRAPH", help="graph file or embedded example")
    val.add_argument("--theta", type=_positive, required=True)
    val.add_argument("--lambda", dest="lam", type=_positive, required=True)
    val.add_argument("--cbar", type=_positive, required=True)
    val.add_argument("--tau-M", dest="tau_M", type=_positive, required=True)
    val.add_argument("--tau-m", dest="tau_m", type=_finite, default=0.0)
    val.add_argument("--runs", type=_count, default=100)
    val.add_argument("--duration", type=_positive, default=20.0)
    val.add_argument("--output-dt", type=_positive, default=0.05)
    val.add_argument("--seed", type=_seed, default=0)
    val.add_argument("--v0", type=_finite, default=0.0, help="leader velocity (m = 1)")
    val.add_argument("--tolerance", type=_positive, default=1e-3,
                     help="pass when final error <= tolerance x max error (default 1e-3)")
    val.add_argument("--jobs", type=_count, default=None, help="worker processes (default: "
                     "all cores)")
    val.add_argument("--no-bound", action="store_true",
                     help="skip the Theorem 24 certificate and the (2.23) check")
    val.add_argument("--json", action="store_true")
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
    from .robot_scenarios import robot_scenario_names
    from .simulate import simulate

    if args.scenario in robot_scenario_names() and args.scenario not in scenario_names():
        return _cmd_run_robots(args, out)
    if args.no_compare:
        raise InputError("--no-compare applies to the robot scenarios of Chapter 4 only")
    sc = resolve_scenario(args.scenario, seed=args.seed)
    if args.duration is not None:
        sc = sc.with_changes(duration=args.duration)
    result = simulate(sc, method=args.method or "exact")
    summary = {"scenario": sc.name, "graph": [n.name for n in sc.networks],
               "gains": sc.gains.as_dict(), "tau_m": sc.tau_m, "tau_M": sc.tau_M,
               "seed": sc.seed, "leader_input": sc.leader_input.describe(),
               "delta0": sc.delta0, "formation": sc.formation.describe(),
               **result.summary()}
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
    out_dir = Path(args.out) if args.out else Path("sim-out") / sc.name
    if args.no_plots:
        plots = None
    else:
        from .plots import write_all

        def plots(folder):
            return write_all(result, folder)
    summary["written"] = _write_outputs(out_dir, summary, plots,
                                        (args.trajectory, result.write_trajectory_csv))
    if args.json:
        out.write(json.dumps(summary, indent=2) + "\n")
    else:
        out.write(_format_summary(summary))
    return EXIT_FAILED if result.diverged or _collided(collision) else 0


def _write_outputs(out_dir, summary, write_plots, trajectory):
    """Write the figures (``write_plots(out_dir)``), ``summary.json`` and the trajectory CSV
    (``trajectory = (path, writer)``); return the paths written."""
    written = []
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if write_plots is not None:
            written = [str(p) for p in write_plots(out_dir)]
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True))
        written.append(str(out_dir / "summary.json"))
        if trajectory[0]:
            trajectory[1](trajectory[0])
            written.append(trajectory[0])
    except OSError as exc:
        raise InputError(f"cannot write output: {exc}") from None
    return written


#: Relative slack of the speed and turn-rate limit checks (the saturation is exact up to
#: rounding of the integrator's arithmetic).
_LIMIT_RTOL = 1e-9


def _cmd_run_robots(args, out):
    """``run`` for the unicycle scenarios of Chapter 4 (:mod:`sim_validate.robots`)."""
    from .robot_scenarios import ROBOT_SCENARIOS, load_robot_scenario
    from .robots import (
        compare_collision_modes,
        extra_path_length,
        simulate_robots,
        write_robot_plots,
    )

    if args.method is not None:
        raise InputError(f"--method does not apply to {args.scenario}: the robot loop is "
                         "nonlinear and is integrated by RK4 (sim_validate.robots)")
    spec = ROBOT_SCENARIOS[args.scenario]
    overrides = {} if args.duration is None else {"duration": args.duration}
    sc = load_robot_scenario(args.scenario, seed=args.seed, **overrides)
    start = time.perf_counter()
    comparison = None
    if sc.collision != "none" and not args.no_compare:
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
    seconds = time.perf_counter() - start
    summary = {"scenario": sc.name, "description": spec.description, "source": spec.source,
               "graph": sc.graph.name, "gains": sc.gains.as_dict(), "pid": list(sc.pid),
               "tau_m": sc.tau_m, "tau_M": sc.tau_M, "seed": sc.seed,
               "formation": sc.formation.describe(), "collision_mode": sc.collision,
               "R": sc.R, "r": sc.r, "v_max": sc.v_max, "omega_max": sc.omega_max,
               **result.summary()}
    summary["limits_respected"] = bool(
        result.max_speed <= sc.v_max * (1 + _LIMIT_RTOL)
        and result.max_turn_rate <= sc.omega_max * (1 + _LIMIT_RTOL))
    summary["seconds"] = seconds  # every run of the batch (the comparison included)
    bound = summary["min_distance_lower_bound"]
    summary["collided"] = bool(summary["min_distance"] <= 2 * sc.r)
    summary["contact_excluded"] = bool(bound is not None and bound > 2 * sc.r)
    if comparison is not None:
        summary["comparison"] = comparison
    out_dir = Path(args.out) if args.out else Path("sim-out") / sc.name
    plots = None if args.no_plots else (lambda folder: write_robot_plots(result, folder))
    summary["written"] = _write_outputs(out_dir, summary, plots,
                                        (args.trajectory, result.write_trajectory_csv))
    if args.json:
        out.write(json.dumps(summary, indent=2) + "\n")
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
    lines.append(f"  simulated in {s['seconds']:.3f} s; wrote {len(s['written'])} files")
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
    if s["diverged"]:
        lines.append(f"  DIVERGED at t = {s['diverged_at']:.6g} s")
    lines += [
        f"  final tracking error sum_i ||e_i|| = {_fmt(s['final_tracking_error'])} "
        f"(max {_fmt(s['max_tracking_error'])}); final position error "
        f"{_fmt(s['final_position_error'])}, velocity error {_fmt(s['final_velocity_error'])}",
        f"  estimation error: final {_fmt(s['final_estimation_error'])}, max "
        f"{_fmt(s['max_estimation_error'])}",
        f"  estimated decay rate {_fmt(s['decay_rate'])} 1/s",
    ]
    b = s["bound_2_23"]
    if b.get("worst_ratio") is not None:
        lines.append(f"  bound (2.23): worst observed/claimed = {_fmt(b['worst_ratio'])} at t = "
                     f"{_fmt(b['worst_time'])} s "
                     + ("(certified gains)" if b["applies"] else f"({b['reason']})"))
    else:
        lines.append(f"  bound (2.23): not evaluated ({b.get('reason')})")
    lines += _collision_lines(s)
    lines.append(f"  simulated in {s['seconds']:.3f} s; wrote {len(s.get('written', []))} files")
    for path in s.get("written", []):
        lines.append(f"    {path}")
    return "\n".join(lines) + "\n"


def _cmd_validate(args, out):
    from synth.examples import resolve_graphs

    from .model import Gains
    from .validate import validate

    graphs = resolve_graphs(args.graph)
    if len(graphs) != 1:
        raise InputError(f"{args.graph}: validate takes one graph, not a switching set")
    network = graphs[0][0]
    network.check_spanning_tree()
    if not 0 <= args.tau_m < args.tau_M:
        raise InputError(f"tau_m must be in [0, tau_M), got tau_m = {args.tau_m}, "
                         f"tau_M = {args.tau_M}")
    gains = Gains(args.theta, args.lam, args.cbar)
    bound = None
    if not args.no_bound:
        from synth.theorem24 import theorem24

        from .lyapunov import bound_constants

        bound = bound_constants(theorem24(network, args.tau_M, tau_m=args.tau_m), gains)
    report = validate(network, gains, args.tau_M, args.tau_m, runs=args.runs,
                      duration=args.duration, output_dt=args.output_dt, seed=args.seed,
                      leader_v0=args.v0, tolerance=args.tolerance, jobs=args.jobs, bound=bound)
    d = report.as_dict()
    d.update(graph=network.name, gains=gains.as_dict(), tau_M=args.tau_M, tau_m=args.tau_m,
             duration=args.duration, seed=args.seed,
             certified=bool(bound and bound["applies"]))
    if args.json:
        out.write(json.dumps(d, indent=2) + "\n")
    else:
        out.write(
            f"sim-validate validate: {network.name}, theta = {args.theta:g}, lambda = "
            f"{args.lam:g}, cbar = {args.cbar:g}, tau in ({args.tau_m:g}, {args.tau_M:g}) s\n"
            f"  {report.passed}/{report.runs} runs passed (final error <= {args.tolerance:g} x "
            f"max, {args.duration:g} s each)\n"
            f"  worst final error {report.worst_final_error:.4g}; decay rate: worst "
            f"{report.worst_decay_rate:.4g} 1/s, median {report.median_decay_rate:.4g} 1/s\n"
            + (f"  bound (2.23) (certified gains): worst observed/claimed "
               f"{report.bound['worst_ratio']:.4g}, {report.bound['violations']} violations\n"
               if report.bound else "  bound (2.23): gains not certified by Theorem 24\n")
            + "".join(f"  failed: run {f['run']} (sampling seed {f['sampling_seed']}, initial "
                      f"seed {f['initial_seed']}), final error {f['final_error']:.3g}\n"
                      for f in report.failures[:10])
            + f"  {report.seconds:.1f} s on {report.jobs} process"
            f"{'es' if report.jobs > 1 else ''}\n")
    return 0 if report.passed == report.runs else EXIT_FAILED


def _cmd_examples(args, out):
    from .examples import load_example_scenario, scenario_names, scenario_text
    from .robot_scenarios import ROBOT_SCENARIOS, robot_scenario_text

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
        out.write(json.dumps(rows, indent=2) + "\n")
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        out.write(f"{r['name']:<{width}}  {r['description']}\n")
    return 0


def main(argv=None):
    """Run ``sim-validate`` and return the exit status."""
    args = get_parser().parse_args(argv)
    return run_main("sim-validate", args.handler, args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
