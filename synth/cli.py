"""Command-line interface ``synth`` (a thin layer over :mod:`synth`).

``synth gains [GRAPH ...]``
    For one graph, the design card first (:mod:`synth.design`: the thesis's gains and a tuned
    triple, each certified by the sampled-data certificate engine, the best checked by
    simulation), then Theorem 24's analytic region; ``--analytic-only`` prints Theorem 24
    alone.  Several graphs (a switching set): Theorem 29.  No GRAPH: the default example
    (Figure 2.3, ``tau_M = 0.1 s``).  GRAPH is a graph file or the name of an embedded example
    (``synth examples`` lists them).
``synth certify GRAPH --theta T --lambda L --cbar C``, ``synth tune GRAPH``
    The certificate engine (:mod:`synth.certify.network`) on given gains, and its tuner.
``synth sweep [GRAPH] [--theta GRID] [--lambda GRID] [--cbar GRID] [--tau-M GRID] [--out DIR]``
    The certificate engine on a grid, beside the synchronous periodic limit, with a stability
    map (:mod:`synth.sweep`; campaigns of :mod:`synth.campaign`: ``--jobs``, ``--resume``).
``synth examples [NAME]``
    List the embedded examples, or print one as a graph file.

Sampling bounds follow one rule for every command (:func:`synth.examples.resolve_sampling`):
an embedded example's own τ_m and τ_M unless given; τ_m = 0 for graph files.

Exit status: 0 on success, 2 for bad input (one line on stderr naming the culprit), 3 when no
verified certificate can be produced (or the design card's simulation check fails), 130/143
after SIGINT/SIGTERM, 1 for an unexpected internal error.  Long computations draw a progress
line on stderr when it is a terminal (``--quiet`` turns it off).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from . import __version__
from .certify.network import NETWORK_METHODS  # the network commands' --method choices
from .cliutil import (
    Parser,
    add_campaign_options,
    add_engine_options,
    add_quiet,
    campaign_folder,
    finite_float,
    nonnegative_int,
    positive_float,
    positive_int,
    run_main,
)
from .exceptions import InputError
from .fileio import dumps_json

__all__ = ["get_parser", "main"]


_Parser = Parser
_finite_float = finite_float
_positive_float = positive_float
_positive_int = positive_int


def get_parser() -> argparse.ArgumentParser:
    """The :mod:`argparse` parser of ``synth``."""
    from .formulas import FORMULA_SETS
    from .omega import OMEGA_METHODS

    parser = _Parser(prog="synth", description="Certified gain synthesis for observer-based "
                     "leader-following consensus under asynchronous sampling (Ajwad, 2020).")
    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True

    gains = sub.add_parser("gains", help="certified gains (design card) and Theorem 24, or "
                           "Theorem 29 for several graphs",
                           description="Certified usable gains for the graph and tau_M (the "
                           "thesis's gains and a tuned triple, certified by sampled-data LMIs "
                           "re-verified in numpy, the best checked by simulation), then "
                           "Theorem 24's analytic region: Omega, P, Q, the constants of "
                           "Appendix A and its recommended gains.")
    gains.add_argument("graphs", nargs="*", metavar="GRAPH",
                       help="graph file (JSON/YAML) or embedded example name; several graphs "
                       "form a switching set (default: thesis-fig-2.3)")
    gains.add_argument("--tau-M", dest="tau_M", type=_finite_float, metavar="S",
                       help="maximum sampling interval tau_M of (2.12), seconds (default: the "
                       "example's own; required for graph files)")
    gains.add_argument("--tau-m", dest="tau_m", type=_finite_float, metavar="S",
                       help="minimum sampling interval tau_m (default: the example's, else 0)")
    gains.add_argument("--delta0", type=_finite_float, default=0.0, metavar="X",
                       help="bound on the leader input ||u0|| (Assumption 17), default 0")
    gains.add_argument("--dimension", type=_positive_int, default=1, metavar="M",
                       help="spatial dimension m (default 1)")
    gains.add_argument("--formulas", default=None, choices=sorted(FORMULA_SETS), metavar="NAME",
                       help=f"formula set ({', '.join(sorted(FORMULA_SETS))}; default: the "
                       "library default)")
    gains.add_argument("--omega-method", default="auto", choices=OMEGA_METHODS,
                       help="how Omega is computed (default auto: optimised LMI for small "
                       "graphs, M-matrix closed form for large ones)")
    gains.add_argument("--json", action="store_true", help="print one JSON object")
    gains.add_argument("--analytic-only", action="store_true",
                       help="Theorem 24 (or 29) alone: no certificates, no tuning, no "
                       "simulation (about 1.5 s)")
    gains.add_argument("--method", default="auto", choices=NETWORK_METHODS,
                       help="certificate method of the design card (default auto: the "
                       "monolithic wirtinger LMI for small blocks, spectral for large ones)")
    gains.add_argument("--budget", type=_positive_int, default=None, metavar="N",
                       help="tuning candidates of the design card (default 24)")
    gains.add_argument("--time-limit", type=_positive_float, default=None, metavar="S",
                       help="stop tuning after S seconds, keeping the best certified "
                       "candidate (default: no limit)")
    gains.add_argument("--runs", type=nonnegative_int, default=None, metavar="N",
                       help="simulation runs of the design card's check (default 8; 0 skips)")
    gains.add_argument("--seed", type=nonnegative_int, default=0, metavar="N",
                       help="seed of the simulation check (default 0)")
    add_quiet(gains)
    gains.set_defaults(handler=_cmd_gains)

    cert = sub.add_parser("certify", help="certify given gains with a sampled-data LMI",
                          description="Certify exponential stability of the loop (2.17)-(2.19) "
                          "with the given gains for sampling intervals up to tau_M (LMIs "
                          "re-verified in numpy).  Exit 0 when certified, 3 when not.")
    cert.add_argument("graph", metavar="GRAPH", nargs="*",
                      help="graph file or embedded example; a set name (thesis-fig-2.16) or "
                      "several graphs form a switching set: per-mode certificates, the jump "
                      "bound mu and the certified average-dwell-time threshold")
    cert.add_argument("--loop", metavar="FILE", default=None,
                      help="certify the sampled-data loop x' = A x + B K x(t_k) of a JSON/YAML "
                      "file (A, B, K, optional clocks, tau_m, tau_M) instead of a graph, with "
                      "every method that applies")
    cert.add_argument("--theta", type=_positive_float, default=None)
    cert.add_argument("--lambda", dest="lam", type=_positive_float, default=None)
    cert.add_argument("--cbar", type=_positive_float, default=None)
    cert.add_argument("--tau-M", dest="tau_M", type=_positive_float, default=None,
                      help="largest sampling interval (default: the example's own)")
    cert.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=None,
                      help="smallest sampling interval (default: the example's own, else 0)")
    cert.add_argument("--method", default="auto", choices=(*NETWORK_METHODS, "clock", "lifted"),
                      help="certificate method (default auto: the monolithic wirtinger LMI for "
                      "blocks of at most 40 states, the scalable spectral certificate beyond; "
                      "the report names the method of every block)")
    cert.add_argument("--max-tau-M", action="store_true",
                      help="also report the largest certified tau_M (bisection)")
    cert.add_argument("--decay", action="store_true",
                      help="also report the largest certified decay rate (bisection)")
    cert.add_argument("--delta0", type=_finite_float, default=None, metavar="X",
                      help="also certify an ultimate bound on sum ||e_i|| for ||u0|| <= X")
    cert.add_argument("--no-decompose", action="store_true",
                      help="certify the whole loop instead of its strongly connected blocks")
    cert.add_argument("--formation", metavar="FILE", default=None,
                      help="certify the formation error of (3.5)-(3.7) for the formation of a "
                      "scenario file (its 'formation' section) or of a file holding only that "
                      "mapping (the same loop, Appendix C: the same certificate)")
    cert.add_argument("--attack", action="store_true",
                      help="with --max-tau-M: also search destabilising schedules (synth "
                      "attack) and print the bracket certified tau_M <= true limit <= "
                      "smallest destabilising tau_M found, with their ratio")
    cert.add_argument("--alpha", type=_positive_float, default=None, metavar="RATE",
                      help="switching set: certify at this rate between switchings only "
                      "(default: search it for the smallest dwell-time threshold)")
    cert.add_argument("--average-dwell", dest="average_dwell", type=_positive_float,
                      default=None, metavar="S",
                      help="switching set: also report the certified decay rate for this "
                      "average dwell time")
    cert.add_argument("--json", action="store_true")
    add_quiet(cert)
    cert.set_defaults(handler=_cmd_certify)

    att = sub.add_parser("attack", help="search sampling schedules under which the loop grows",
                         description="Search cyclic sampling schedules with intervals in "
                         "(tau_m, tau_M) for the largest growth rate of the loop (synchronous "
                         "periodic, synchronous cyclic patterns, per-link phases and patterns): "
                         "an upper bracket on the true stability limit.  Exit 0; with --decay, "
                         "exit 3 when a schedule decays slower than the rate.")
    att.add_argument("graph", metavar="GRAPH", nargs="?", default=None,
                     help="graph file or embedded example")
    att.add_argument("--loop", metavar="FILE", default=None,
                     help="attack the sampled-data loop of a file (as synth certify --loop)")
    att.add_argument("--theta", type=_positive_float, default=None)
    att.add_argument("--lambda", dest="lam", type=_positive_float, default=None)
    att.add_argument("--cbar", type=_positive_float, default=None)
    att.add_argument("--tau-M", dest="tau_M", type=_positive_float, default=None,
                     help="largest sampling interval (default: the example's own)")
    att.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=None,
                     help="smallest sampling interval (default: the example's own, else 0)")
    att.add_argument("--range", nargs=2, type=_positive_float, default=None,
                     metavar=("LO", "HI"),
                     help="search at several tau_M from LO to HI (--points of them) and print "
                     "the worst growth rate found at each")
    att.add_argument("--points", type=_positive_int, default=5, metavar="N",
                     help="tau_M values of --range (default 5)")
    att.add_argument("--min-tau", action="store_true",
                     help="also scale the best destabilising pattern down to the smallest "
                     "tau_M at which it still grows")
    att.add_argument("--decay", type=_positive_float, default=None, metavar="RATE",
                     help="decay attack: report whether some schedule decays slower than RATE "
                     "(a certified decay rate is refuted by one; exit 3)")
    att.add_argument("--schedule", metavar="FILE.csv", default=None,
                     help="write the best schedule as a receiver,sender,time CSV for "
                     "sim-validate (a scenario's sampling.schedule)")
    att.add_argument("--duration", type=_positive_float, default=20.0, metavar="S",
                     help="length of the written schedule (default 20 s)")
    att.add_argument("--seed", type=nonnegative_int, default=0, metavar="N",
                     help="seed of the random restarts (default 0)")
    att.add_argument("--time-limit", type=_positive_float, default=None, metavar="S",
                     help="start no new search family after S seconds")
    att.add_argument("--json", action="store_true")
    add_quiet(att)
    att.set_defaults(handler=_cmd_attack)

    tune = sub.add_parser("tune", help="search (theta, lambda, cbar) maximising the certified "
                          "decay rate")
    tune.add_argument("graph", metavar="GRAPH")
    tune.add_argument("--tau-M", dest="tau_M", type=_positive_float, default=None,
                      help="largest sampling interval (default: the example's own)")
    tune.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=None,
                      help="smallest sampling interval (default: the example's own, else 0)")
    tune.add_argument("--method", default="auto", choices=NETWORK_METHODS,
                      help="certificate method (default auto, as synth certify)")
    add_engine_options(tune, "candidates")
    tune.add_argument("--budget", type=_positive_int, default=24,
                      help="gain triples to evaluate (default 24)")
    tune.add_argument("--time-limit", type=_positive_float, default=None, metavar="S",
                      help="start no candidate after S seconds; return the best certified one "
                      "found so far (exit 3 if none)")
    tune.add_argument("--json", action="store_true")
    add_quiet(tune)
    tune.set_defaults(handler=_cmd_tune)

    sweep = sub.add_parser("sweep", help="certificates on a grid of (theta, lambda, cbar, tau_M) "
                           "and a stability map",
                           description="Certify every point of a grid over any of theta, "
                           "lambda, cbar and tau_M, beside the synchronous periodic limit of its "
                           "gains (optionally the largest certified tau_M, the attack bound and "
                           "a batch of simulated runs).  GRID: a value, a list 1,2,3 or a range "
                           "LO:HI:N (LO:HI:Nlog for log spacing); an axis not given takes the "
                           "example's or scenario's value.  With --out: the table (results.csv), "
                           "sweep.json and the stability map (PNG and SVG).  Exit 0 when some "
                           "point is certified and no simulation contradicts a certificate, "
                           "else 3.")
    sweep.add_argument("graph", metavar="GRAPH", nargs="?", default=None,
                       help="graph file, embedded example or scenario file (default "
                       "thesis-fig-2.3)")
    for flag, dest in (("--theta", "theta"), ("--lambda", "lam"), ("--cbar", "cbar"),
                       ("--tau-M", "tau_M")):
        sweep.add_argument(flag, dest=dest, default=None, metavar="GRID",
                           help=f"values of {flag[2:]} (default: the target's own)")
    sweep.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=None,
                       help="smallest sampling interval (default: the example's own, else 0)")
    sweep.add_argument("--x", default=None, choices=("theta", "lambda", "cbar", "tau_M"),
                       help="horizontal axis of the map (default: the first swept axis)")
    sweep.add_argument("--y", default=None, choices=("theta", "lambda", "cbar", "tau_M"),
                       help="vertical axis of the map (default: the second swept axis)")
    sweep.add_argument("--method", default="auto", choices=NETWORK_METHODS,
                       help="certificate method (default auto, as synth certify)")
    sweep.add_argument("--no-screen", action="store_true",
                       help="solve the LMIs even where tau_M reaches the periodic limit (where "
                       "no certificate can exist)")
    sweep.add_argument("--max-tau-M", action="store_true",
                       help="also the largest certified tau_M of every gain triple")
    sweep.add_argument("--attack", action="store_true",
                       help="also the attack bound of every gain triple (synth certify "
                       "--max-tau-M --attack; minutes per triple)")
    sweep.add_argument("--validate", type=_positive_int, default=None, metavar="RUNS",
                       help="simulate RUNS seeded asynchronous runs at every point")
    sweep.add_argument("--seed", type=nonnegative_int, default=0, metavar="N",
                       help="seed of the simulated runs (the same at every point; default 0)")
    add_campaign_options(sweep, "points", "sweep.json, the per-gain table gains/results.csv "
                         "and the stability map (stability-map.png, .svg); without --out "
                         "nothing is written")
    sweep.add_argument("--json", action="store_true",
                       help="print the summary and every row as one JSON object")
    add_quiet(sweep)
    sweep.set_defaults(handler=_cmd_sweep)

    examples = sub.add_parser("examples", help="list the embedded examples, or print one")
    examples.add_argument("name", nargs="?", help="print this example as a graph file")
    examples.add_argument("--json", action="store_true", help="print the list as JSON")
    examples.set_defaults(handler=_cmd_examples)
    return parser


def _resolve(specs):
    from .examples import DEFAULT_EXAMPLE, resolve_graphs

    specs = specs or [DEFAULT_EXAMPLE]
    graphs = []
    for spec in specs:
        graphs.extend(resolve_graphs(spec))
    return graphs


def _sampling(args, graphs):
    from .examples import resolve_sampling

    return resolve_sampling(graphs, args.tau_M, args.tau_m)


def _cmd_gains(args, out):
    graphs = _resolve(args.graphs)
    sampling = _sampling(args, graphs)
    options = dict(tau_m=sampling.tau_m, delta0=args.delta0, dimension=args.dimension,
                   formulas=args.formulas, omega_method=args.omega_method)
    if len(graphs) > 1:
        return _gains_switching(args, out, graphs, sampling, options)
    return _gains_one_graph(args, out, graphs, sampling, options)


def _gains_switching(args, out, graphs, sampling, options):
    """``synth gains`` on a switching set: Theorem 29, after the certificate of
    :mod:`synth.switched` (unless ``--analytic-only``)."""
    from .report import format_theorem29
    from .theorem29 import theorem29

    result = theorem29([net for net, _ in graphs], sampling.tau_M, **options)
    cert, note = None, None
    if not args.analytic_only:
        cert, note = _switching_card(args, graphs, sampling)
    if args.json:
        data = result.to_dict()
        data["sampling"] = sampling.as_dict()
        data["certified"] = None if cert is None else _without_timings(cert.as_dict())
        if note is not None:
            data["certified_note"] = note
        out.write(dumps_json(data) + "\n")
    else:
        text = format_theorem29(result)
        if not args.analytic_only:
            text = _switching_card_text(cert, note, result) + "\n\n" + text
        out.write(text + "\n")
    return 0 if cert is None or cert.certified else 3


def _gains_one_graph(args, out, graphs, sampling, options):
    """``synth gains`` on one graph: the design card (unless ``--analytic-only``), then
    Theorem 24."""
    from .progress import progress_for
    from .report import format_theorem24
    from .theorem24 import theorem24

    network, example = graphs[0]
    result = theorem24(network, sampling.tau_M, **options)
    card = None
    if not args.analytic_only:
        from .design import DEFAULT_RUNS, DEFAULT_TUNE_BUDGET, design_card

        with progress_for(args, "synth gains") as progress:
            card = design_card(network, sampling, example, method=args.method,
                               budget=args.budget or DEFAULT_TUNE_BUDGET,
                               time_limit=args.time_limit,
                               runs=DEFAULT_RUNS if args.runs is None else args.runs,
                               seed=args.seed, analytic=result, progress=progress)
    from .design import card_status

    status = 0 if card is None else card_status(card)
    if args.json:
        data = result.to_dict()
        data["sampling"] = sampling.as_dict()
        if card is not None:
            data["certified"] = card.certified_dict()
            data["design"] = card.as_dict()
        out.write(dumps_json(data) + "\n")
        return status
    if card is None:
        out.write(format_theorem24(result, example) + "\n")
        return status
    out.write(_design_card_text(card, result, example) + "\n")
    return status


def _design_card_text(card, result, example):
    """The design card, then Theorem 24 with the decay rate the simulation check measured."""
    from .report import format_analytic_decay, format_design_card, format_theorem24

    alpha = alpha_note = None
    if card.validation is not None and card.validation.get("alpha_2_23") is not None:
        alpha = card.validation["alpha_2_23"]
        alpha_note = (f"the {card.validation['runs']} initial states of the simulation check, "
                      "at the gains recommended below")
    else:
        alpha_note = "no simulation check ran to evaluate it"
    header = (f"Theorem 24 — the thesis's analytic guarantee, not a design (formula set "
              f"'{result.formulas}')")
    return (format_design_card(card, result) + "\n\n" + "=" * 78 + "\n" + format_theorem24(
        result, example, header=header,
        guarantee_lines=format_analytic_decay(result, alpha, alpha_note)))


def _switching_card(args, graphs, sampling):
    """The certificate of :mod:`synth.switched` at the thesis's gains of the set's examples;
    ``(None, why)`` for graphs that carry no common gains."""
    from .progress import progress_for
    from .switched import certify_switching

    gain_sets = [ex.gains[0] if ex is not None and ex.gains else None for _, ex in graphs]
    if any(g is None for g in gain_sets) or any(g != gain_sets[0] for g in gain_sets):
        return None, ("no common gains to certify (graph files, or examples with different "
                      "gains): pass them to synth certify GRAPH GRAPH ... --theta --lambda "
                      "--cbar")
    g = gain_sets[0]
    with progress_for(args, "synth gains (switching certificate)", unit="LMI") as progress:
        cert = certify_switching([net for net, _ in graphs], g["theta"], g["lambda"],
                                 g["cbar"], sampling.tau_M, progress=progress)
    return cert, None


def _switching_card_text(cert, note, result):
    from .report import format_switching_certificate

    theorem = result.values["adt_threshold"]
    if cert is None:
        return f"Certified average dwell time: {note}"
    if cert.certified:
        head = (f"Certified average dwell time at the thesis's gains: tau_a* = "
                f"{cert.adt_threshold:.4g} s (Theorem 29, formula set '{result.formulas}', at "
                f"its own gains: {theorem:.4g} s)")
    else:
        head = (f"Certified average dwell time at the thesis's gains: none ({cert.status}); "
                f"Theorem 29 (formula set '{result.formulas}'): {theorem:.4g} s")
    return head + "\n" + format_switching_certificate(cert, _result_sampling(result))


def _result_sampling(result):
    """The sampling line of a Theorem 29 result."""
    return f"tau_m = {result.tau_m:g} s, tau_M = {result.tau_M:g} s"


def _one_graph(spec):
    graphs = _resolve([spec])
    if len(graphs) != 1:
        raise InputError(f"{spec}: expected one graph, not a switching set")
    network = graphs[0][0]
    from .theorem24 import check_network

    check_network(network)
    return network, graphs


def _spectral_lines(c):
    """One line per distinct spectral block: its size and the form that decided it
    (``dense``, ``polynomial`` or ``modal``; :func:`synth.certify.spectral.forms_for`)."""
    lines = []
    for k, row in enumerate(c.components):
        if row.get("method") != "spectral" or row.get("same_as", k) != k:
            continue
        kappa = row.get("kappa")
        lines.append(f"  {row['name']}: spectral, {row.get('structure')} form "
                     f"({row.get('followers')} followers, {row.get('clocks')} links"
                     + (f", kappa {kappa:.3g}" if row.get("structure") == "modal"
                        and kappa is not None else "") + f"): {row['status']}")
    return lines


def _format_certificate(c, sampling):
    g = c.gains
    lines = [f"synth certify: theta = {g['theta']:g}, lambda = {g['lambda']:g}, cbar = "
             f"{g['cbar']:g}, method {c.method}",
             f"  sampling: {sampling.describe()}",
             f"  {'CERTIFIED' if c.certified else 'NOT CERTIFIED'}: {c.status}"
             + (f" (verified margin {c.margin:.3g})" if c.margin is not None else "")]
    if c.decomposed:
        what = ("observer links and followers, one clock each" if c.method == "lifted"
                else "strongly connected components")
        lines.append(f"  the loop is block-triangular: {len(c.components)} blocks ({what}) "
                     "certified separately")
    lines += _spectral_lines(c)
    if c.decay_rate is not None:
        lines.append(f"  certified decay rate: {c.decay_rate:.4g} 1/s")
    if c.tau_M_max is not None:
        lines.append(f"  largest certified tau_M: {c.tau_M_max:.4g} s")
    b = getattr(c, "bracket", None)
    if b is not None:
        if b["min_tau"] is None:
            lines.append(f"  attack: no destabilising schedule found up to "
                         f"{b['searched_up_to']:.4g} s: no upper bracket")
        else:
            lines.append(f"  bracket: {b['certified']:.4g} s <= true limit <= {b['min_tau']:.4g} s "
                         f"(destabilising {b['kind']}); certified / attack = {b['ratio']:.3g}")
    if c.formation is not None:
        lines.append(f"  formation ({c.formation}): every figure above holds for the formation "
                     "error e_i = x_i - x_0 - f_i (Appendix C: (3.5)-(3.7) is the consensus "
                     "loop in x - f, E-C.2)")
    if c.delta0 is not None:
        ub = "none certified" if c.ultimate_bound is None else f"{c.ultimate_bound:.4g}"
        lines.append(f"  ultimate bound on sum_i ||e_i|| for ||u0|| <= {c.delta0:g}: {ub}")
    return "\n".join(lines)


def _cmd_certify(args, out):
    from .certify.network import certify_network
    from .progress import progress_for

    if args.loop is not None:
        return _cmd_certify_loop(args, out)
    _need_graph_and_gains(args, "synth certify")
    graphs = _resolve(args.graph)
    if len(graphs) > 1:
        return _cmd_certify_switching(args, graphs, out)
    if args.alpha is not None or args.average_dwell is not None:
        raise InputError("--alpha and --average-dwell apply to a switching set (several graphs)")
    if args.method == "clock":
        raise InputError("--method clock needs a single sampling clock: it certifies a loop "
                         "file (--loop), not a network (one clock per link)")
    network, graphs = _one_graph(args.graph[0])
    sampling = _sampling(args, graphs)
    if args.delta0 is not None and args.delta0 < 0:
        raise InputError(f"delta0 must be >= 0, got {args.delta0!r}")
    formation = None
    if args.formation is not None:
        from .formation import read_formation_file

        formation = read_formation_file(args.formation, network.N)
    if args.attack and not args.max_tau_M:
        raise InputError("--attack brackets the largest certified tau_M: give --max-tau-M too")
    with progress_for(args, "synth certify", unit="LMI") as progress:
        if args.method == "lifted":
            cert = _certify_lifted_network(args, network, sampling, formation, progress)
        else:
            cert = certify_network(network, args.theta, args.lam, args.cbar, sampling.tau_M,
                                   sampling.tau_m, args.method, decay=args.decay,
                                   max_tau=args.max_tau_M, delta0=args.delta0,
                                   decompose=not args.no_decompose, progress=progress,
                                   formation=formation)
    if args.attack:
        from .attack import bracket

        with progress_for(args, "synth certify (attack)", unit="schedule") as progress:
            cert.bracket = bracket(network, args.theta, args.lam, args.cbar, sampling.tau_m,
                                   cert.tau_M_max, progress=progress)
    return _write_certificate(args, out, cert, sampling, progress,
                              lambda: _format_certificate(cert, sampling))


def _certify_lifted_network(args, network, sampling, formation, progress):
    """``--method lifted`` on a graph (:func:`synth.certify.network.certify_network_lifted`)."""
    from .certify.network import certify_network_lifted

    for flag, value in (("--delta0", args.delta0), ("--no-decompose", args.no_decompose or None)):
        if value is not None:
            raise InputError(f"{flag} is not available with --method lifted")
    cert = certify_network_lifted(network, args.theta, args.lam, args.cbar, sampling.tau_M,
                                  sampling.tau_m, max_tau=args.max_tau_M, progress=progress)
    if not args.decay:
        cert.decay_rate = None
    if formation is not None:  # the same loop (synth.formation): the same certificate
        cert.formation = formation.description
    return cert


def _write_certificate(args, out, cert, sampling, progress, text):
    """The end of ``synth certify``: the solver time on a terminal, then the JSON or the text
    (``text()``); exit 0 when certified, 3 when not."""
    if progress.enabled:
        print(f"synth certify: {cert.solve_seconds:.2f} s", file=sys.stderr)
    if args.json:
        data = _without_timings(cert.as_dict())
        data["sampling"] = sampling.as_dict()
        out.write(dumps_json(data) + "\n")
    else:
        out.write(text() + "\n")
    return 0 if cert.certified else 3


def _cmd_certify_switching(args, graphs, out):
    from .progress import progress_for
    from .switched import certify_switching

    for flag, value in (("--formation", args.formation), ("--delta0", args.delta0),
                        ("--max-tau-M", args.max_tau_M or None), ("--decay", args.decay or None),
                        ("--no-decompose", args.no_decompose or None)):
        if value is not None:
            raise InputError(f"{flag} is not available for a switching set")
    if args.method not in ("auto", "wirtinger"):
        raise InputError(f"a switching set is certified with the wirtinger functional, not "
                         f"--method {args.method}")
    sampling = _sampling(args, graphs)
    with progress_for(args, "synth certify (switching)", unit="LMI") as progress:
        cert = certify_switching([net for net, _ in graphs], args.theta, args.lam, args.cbar,
                                 sampling.tau_M, alpha=args.alpha,
                                 average_dwell=args.average_dwell, progress=progress)
    from .report import format_switching_certificate

    return _write_certificate(args, out, cert, sampling, progress,
                              lambda: format_switching_certificate(cert, sampling.describe()))


def _need_graph_and_gains(args, prog):
    """A graph and the three gains, unless ``--loop`` is given (one line, exit 2)."""
    graphs = args.graph if isinstance(args.graph, list) else [args.graph]
    if not [g for g in graphs if g is not None]:
        raise InputError(f"{prog}: give a GRAPH (or --loop FILE)")
    missing = [flag for flag, v in (("--theta", args.theta), ("--lambda", args.lam),
                                    ("--cbar", args.cbar)) if v is None]
    if missing:
        raise InputError(f"{prog}: the gains are required with a graph: {', '.join(missing)}")


def _loop_sampling(args, loop):
    from .validation import sampling_bounds

    tau_M = args.tau_M if args.tau_M is not None else loop.tau_M
    if tau_M is None:
        raise InputError(f"{loop.source}: no tau_M in the file: pass --tau-M")
    tau_m = args.tau_m if args.tau_m is not None else (loop.tau_m or 0.0)
    return sampling_bounds(tau_m, tau_M)


def _cmd_certify_loop(args, out):
    from .loopfile import read_loop_file
    from .progress import progress_for

    _check_loop_options(args)
    loop = read_loop_file(args.loop)
    tau_m, tau_M = _loop_sampling(args, loop)
    methods = _loop_methods(args)
    rows = []
    with progress_for(args, "synth certify (loop)", unit="LMI") as progress:
        for method in methods:
            row = _certify_loop_method(args, loop, method, tau_m, tau_M, progress)
            rows.append(row)
            if row["applies"] and progress is not None:
                progress.update(1, status=method)
    certified = any(r.get("certified") for r in rows)
    data = {"loop": loop.as_dict(), "tau_m": tau_m, "tau_M": tau_M, "methods": rows,
            "certified": certified}
    from .report import format_loop_certificates

    _emit(args, out, data, format_loop_certificates)
    return 0 if certified else 3


def _check_loop_options(args):
    """Refuse the options of ``synth certify --loop`` that belong to a graph."""
    if args.graph or any(v is not None for v in (args.theta, args.lam, args.cbar)):
        raise InputError("--loop takes no GRAPH and no gains (the loop's K is in the file)")
    for flag, value in (("--formation", args.formation), ("--delta0", args.delta0),
                        ("--attack", args.attack or None), ("--decay", args.decay or None)):
        if value is not None:
            raise InputError(f"{flag} is not available with --loop")


def _loop_methods(args):
    """The methods of ``synth certify --loop --method``: every loop method for ``auto``."""
    from .loopfile import LOOP_METHODS

    if args.method == "auto":
        return list(LOOP_METHODS)
    if args.method in LOOP_METHODS:
        return [args.method]
    raise InputError(f"--method {args.method} certifies networks, not a loop (valid with "
                     f"--loop: auto, {', '.join(LOOP_METHODS)})")


def _certify_loop_method(args, loop, method, tau_m, tau_M, progress):
    """One method's row of ``synth certify --loop``: whether it applies (else why not), its
    verdict and, with ``--max-tau-M``, its largest certified tau_M."""
    from .certify import certify, max_tau_M
    from .certify.lifted import certify_lifted, max_tau_lifted
    from .loopfile import applicability

    applies, reason = applicability(loop, method, tau_m)
    row = {"method": method, "applies": applies}
    if not applies:
        row["reason"] = reason
        return row
    if method == "lifted":
        c = certify_lifted(loop.system, tau_M, tau_m)
    else:
        c = certify(loop.system, tau_M, tau_m, method)
    row.update(certified=c.certified, status=c.status, margin=c.margin)
    if args.max_tau_M:
        if method == "lifted":
            best, _ = max_tau_lifted(loop.system, tau_m, hi=tau_M, progress=progress)
        else:
            best, _ = max_tau_M(loop.system, tau_m, method, progress=progress)
        row["tau_M_max"] = best
    return row


def _cmd_attack(args, out):
    from .attack import attack, pattern_schedule, write_schedule_csv
    from .certify.loop import consensus_loop, link_weights
    from .progress import progress_for

    if args.loop is not None:
        return _cmd_attack_loop(args, out)
    _need_graph_and_gains(args, "synth attack")
    network, graphs = _one_graph(args.graph)
    sampling = _sampling(args, graphs)
    system = consensus_loop(network, args.theta, args.lam, args.cbar, structure="full")
    if args.range is not None:
        return _attack_range(args, out, network, system, sampling)
    with progress_for(args, "synth attack", unit="schedule") as progress:
        result = attack(system, sampling.tau_M, sampling.tau_m, seed=args.seed,
                        time_limit=args.time_limit, min_tau=args.min_tau, progress=progress)
    if progress.enabled:
        print(f"synth attack: {result.evaluations} schedules in {result.seconds:.1f} s",
              file=sys.stderr)
    written = None
    if args.schedule is not None:
        links = sorted(link_weights(network))
        instants = pattern_schedule(result.pattern, links, args.duration, sampling.tau_m,
                                    sampling.tau_M)
        write_schedule_csv(instants, args.schedule)
        written = {"path": str(args.schedule), "duration": args.duration,
                   "samples": int(sum(len(t) for t in instants.values()))}
    return _write_attack(args, out, result, graph=network.name,
                         gains={"theta": args.theta, "lambda": args.lam, "cbar": args.cbar},
                         sampling=sampling.as_dict(), schedule=written)


def _attack_range(args, out, network, system, sampling):
    """``synth attack --range LO HI``: the worst growth rate found at each τ_M."""
    import numpy as np

    from .attack import attack_range
    from .progress import progress_for

    lo, hi = args.range
    if not lo < hi:
        raise InputError(f"--range needs LO < HI, got {lo:g} {hi:g}")
    for flag, value in (("--min-tau", args.min_tau or None), ("--schedule", args.schedule),
                        ("--decay", args.decay)):
        if value is not None:
            raise InputError(f"{flag} applies to one tau_M, not to --range")
    taus = np.linspace(lo, hi, args.points) if args.points > 1 else np.array([hi])
    with progress_for(args, "synth attack (range)", unit="schedule") as progress:
        results = attack_range(system, taus, sampling.tau_m, seed=args.seed,
                               progress=progress)
    rows = [{"tau_M": r.tau_M, "growth_rate": r.growth_rate, "destabilising": r.destabilising,
             "kind": r.pattern.kind} for r in results]
    data = {"graph": network.name, "gains": {"theta": args.theta, "lambda": args.lam,
                                             "cbar": args.cbar},
            "tau_m": sampling.tau_m, "range": rows}
    from .report import format_attack_range

    _emit(args, out, data, format_attack_range)
    return 0


def _write_attack(args, out, result, **about):
    """The end of ``synth attack``: the JSON or the text, with the decay attack's verdict;
    exit 3 when a schedule decays slower than ``--decay``, else 0."""
    refuted = None if args.decay is None else bool(result.growth_rate > -args.decay)
    data = result.as_dict()
    data.pop("seconds")
    data.update(about, decay=args.decay, decay_refuted=refuted)
    from .report import format_attack

    _emit(args, out, data, format_attack)
    return 3 if refuted else 0


def _emit(args, out, data, formatter):
    """Write ``data`` as one JSON object (``--json``) or as ``formatter(data)``'s text."""
    out.write((dumps_json(data) if args.json else formatter(data)) + "\n")


def _cmd_attack_loop(args, out):
    from .attack import attack
    from .loopfile import read_loop_file
    from .progress import progress_for

    if args.graph or any(v is not None for v in (args.theta, args.lam, args.cbar)):
        raise InputError("--loop takes no GRAPH and no gains (the loop's K is in the file)")
    if args.schedule is not None:
        raise InputError("--schedule writes a network's links; a loop file has none")
    loop = read_loop_file(args.loop)
    tau_m, tau_M = _loop_sampling(args, loop)
    with progress_for(args, "synth attack (loop)", unit="schedule") as progress:
        result = attack(loop.system, tau_M, tau_m, seed=args.seed, time_limit=args.time_limit,
                        min_tau=args.min_tau, progress=progress)
    return _write_attack(args, out, result, graph=f"loop {loop.source}", loop=loop.as_dict(),
                         gains=None, schedule=None)


def _without_timings(d):
    """A certificate's dict without its solver timings (result files hold results only, so
    that identical runs write identical bytes; timings go to a terminal's stderr)."""
    d.pop("solve_seconds", None)
    for comp in d.get("components", []):
        comp.pop("solve_seconds", None)
    return d


def _format_tune(t, sampling):
    g = t.gains
    return (f"Tuned gains (synth tune, certified decay rate at tau_M = {sampling.tau_M:g} s)\n"
            f"  sampling: {sampling.describe()}\n"
            f"  theta = {g['theta']:.4g}, lambda = {g['lambda']:.4g}, cbar = {g['cbar']:.4g}: "
            f"decay rate {t.decay_rate:.4g} 1/s ({t.certificate.method} certificate, "
            f"margin {t.certificate.margin:.3g}); {len(t.evaluated)} candidates "
            f"({t.screened} ruled out by the synchronous screen without an LMI), stopped by "
            f"{t.stopped}")


def _cmd_tune(args, out):
    from .campaign import probe_scheduler
    from .certify.tune import tune
    from .progress import progress_for

    network, graphs = _one_graph(args.graph)
    sampling = _sampling(args, graphs)
    probe_scheduler(args.scheduler)
    with progress_for(args, "synth tune", total=args.budget, unit="candidate") as progress:
        result = tune(network, sampling.tau_M, sampling.tau_m, args.method, args.budget,
                      time_limit=args.time_limit, progress=progress,
                      jobs=args.jobs or os.cpu_count() or 1, scheduler=args.scheduler)
    if progress.enabled:
        print(f"synth tune: {result.seconds:.1f} s", file=sys.stderr)
    if args.json:
        data = result.as_dict(timings=False)
        data["sampling"] = sampling.as_dict()
        out.write(dumps_json(data) + "\n")
    else:
        out.write(_format_tune(result, sampling) + "\n")
    return 0


def _cmd_sweep(args, out):
    """``synth sweep`` (:mod:`synth.sweep`): every input checked before any work or file."""
    import time

    from .campaign import probe_scheduler
    from .progress import progress_for
    from .sweep import format_sweep, resolve_target, run_sweep, sweep_spec

    directory = campaign_folder(args, "sweep")
    grids = {"theta": args.theta, "lambda": args.lam, "cbar": args.cbar, "tau_M": args.tau_M}
    spec = sweep_spec(resolve_target(args.graph), grids, tau_m=args.tau_m, method=args.method,
                      screen=not args.no_screen, max_tau=args.max_tau_M, attack=args.attack,
                      runs=args.validate or 0, seed=args.seed, x=args.x, y=args.y)
    probe_scheduler(args.scheduler)   # refused in seconds, before any work
    start = time.perf_counter()
    with progress_for(args, "synth sweep", total=spec.n_tasks, unit="task") as progress:
        result = run_sweep(spec, jobs=args.jobs or os.cpu_count() or 1,
                           scheduler=args.scheduler, directory=directory,
                           resume=args.resume is not None, progress=progress)
        on_terminal = progress.enabled
    if on_terminal:  # wall-clock time is in no result: stderr, on a terminal only
        print(f"synth sweep: {spec.n_points} points in {time.perf_counter() - start:.1f} s",
              file=sys.stderr)
    if args.json:
        out.write(dumps_json(result.as_dict(points=True)) + "\n")
    else:
        out.write(format_sweep(result, directory) + "\n")
    return result.exit_status()


def _cmd_examples(args, out):
    from .examples import EXAMPLE_SETS, EXAMPLES, example_text, load_example

    if args.name:
        if args.name in EXAMPLE_SETS:
            raise InputError(f"'{args.name}' is a set of examples: "
                             f"{', '.join(EXAMPLE_SETS[args.name])}; print them one at a time")
        out.write(example_text(args.name))  # raises InputError for an unknown name
        return 0
    rows = []
    for name, ex in EXAMPLES.items():
        net = load_example(name)
        rows.append({"name": name, "followers": net.N, "edges": net.n_edges,
                     "pinned": net.pinned, "tau_m": ex.tau_m, "tau_M": ex.tau_M,
                     "source": ex.source, "description": ex.description,
                     "thesis_gains": list(ex.gains)})
    sets = [{"name": k, "members": list(v)} for k, v in EXAMPLE_SETS.items()]
    if args.json:
        out.write(dumps_json({"examples": rows, "sets": sets}) + "\n")
        return 0
    width = max(len(r["name"]) for r in rows)
    out.write(f"{'name':<{width}}  N  edges  tau_M   source / description\n")
    for r in rows:
        tau = "-" if r["tau_M"] is None else f"{r['tau_M']:g}"
        out.write(f"{r['name']:<{width}}  {r['followers']:<2} {r['edges']:<6} {tau:<7} "
                  f"{r['source']}: {r['description']}\n")
    for s in sets:
        out.write(f"set {s['name']}: {', '.join(s['members'])} (a switching set, Theorem 29)\n")
    out.write("default: thesis-fig-2.3 (tau_M = 0.1 s)\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``synth`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status."""
    args = get_parser().parse_args(argv)
    return run_main("synth", args.handler, args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
