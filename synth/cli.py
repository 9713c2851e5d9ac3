"""Command-line interface ``synth`` (a thin layer over :mod:`synth`).

``synth gains [GRAPH ...]``
    Theorem 24 for one graph, Theorem 29 for several (a switching set).  No GRAPH: the
    default example (Figure 2.3, ``tau_M = 0.1 s``).  GRAPH is a graph file or the name of an
    embedded example (``synth examples`` lists them).
``synth examples [NAME]``
    List the embedded examples, or print one as a graph file.

Exit status: 0 on success, 2 for bad input (one line on stderr naming the culprit), 3 when no
verified certificate can be produced, 1 for an unexpected internal error.
"""

import json
import sys

from . import __version__
from .cliutil import Parser, finite_float, positive_float, positive_int, run_main
from .exceptions import InputError

__all__ = ["get_parser", "main"]


_Parser = Parser
_finite_float = finite_float
_positive_float = positive_float
_positive_int = positive_int


def get_parser():
    """The :mod:`argparse` parser of ``synth``."""
    from .formulas import FORMULA_SETS
    from .omega import OMEGA_METHODS

    parser = _Parser(prog="synth", description="Certified gain synthesis for observer-based "
                     "leader-following consensus under asynchronous sampling (Ajwad, 2020).")
    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.required = True

    gains = sub.add_parser("gains", help="Theorem 24 (one graph) or Theorem 29 (several)",
                           description="Compute Omega, P, Q, the constants of Appendix A, the "
                           "admissible gain region and recommended gains.")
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
    gains.add_argument("--tune", action="store_true", help="also tune (theta, lambda, cbar) "
                       "with the sampled-data certificates of 'synth tune' (slower)")
    gains.set_defaults(handler=_cmd_gains)

    cert = sub.add_parser("certify", help="certify given gains with a sampled-data LMI",
                          description="Certify exponential stability of the loop (2.17)-(2.19) "
                          "with the given gains for sampling intervals up to tau_M (LMIs "
                          "re-verified in numpy).  Exit 0 when certified, 3 when not.")
    cert.add_argument("graph", metavar="GRAPH", help="graph file or embedded example")
    cert.add_argument("--theta", type=_positive_float, required=True)
    cert.add_argument("--lambda", dest="lam", type=_positive_float, required=True)
    cert.add_argument("--cbar", type=_positive_float, required=True)
    cert.add_argument("--tau-M", dest="tau_M", type=_positive_float, required=True)
    cert.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=0.0)
    cert.add_argument("--method", default="wirtinger", choices=("jensen", "wirtinger",
                                                                "looped"))
    cert.add_argument("--max-tau-M", action="store_true",
                      help="also report the largest certified tau_M (bisection)")
    cert.add_argument("--decay", action="store_true",
                      help="also report the largest certified decay rate (bisection)")
    cert.add_argument("--delta0", type=_finite_float, default=None, metavar="X",
                      help="also certify an ultimate bound on sum ||e_i|| for ||u0|| <= X")
    cert.add_argument("--no-decompose", action="store_true",
                      help="certify the whole loop instead of its strongly connected blocks")
    cert.add_argument("--json", action="store_true")
    cert.set_defaults(handler=_cmd_certify)

    tune = sub.add_parser("tune", help="search (theta, lambda, cbar) maximising the certified "
                          "decay rate")
    tune.add_argument("graph", metavar="GRAPH")
    tune.add_argument("--tau-M", dest="tau_M", type=_positive_float, required=True)
    tune.add_argument("--tau-m", dest="tau_m", type=_finite_float, default=0.0)
    tune.add_argument("--method", default="wirtinger", choices=("jensen", "wirtinger",
                                                                "looped"))
    tune.add_argument("--budget", type=_positive_int, default=24,
                      help="gain triples to evaluate (default 24)")
    tune.add_argument("--json", action="store_true")
    tune.set_defaults(handler=_cmd_tune)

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
    examples = [ex for _, ex in graphs]
    tau_M = args.tau_M
    tau_m = args.tau_m
    if tau_M is None:
        known = {ex.tau_M for ex in examples if ex is not None}
        if any(ex is None for ex in examples):
            name = next(net.label for net, ex in graphs if ex is None)
            raise InputError(f"--tau-M is required for graph file '{name}' (only embedded "
                             "examples carry their own tau_M)")
        if None in known:
            name = next(ex.name for ex in examples if ex.tau_M is None)
            raise InputError(f"the thesis gives no tau_M for example '{name}': pass --tau-M")
        if len(known) != 1:
            raise InputError(f"the examples have different tau_M ({sorted(known)}): pass --tau-M")
        tau_M = known.pop()
        if tau_m is None:
            values = {ex.tau_m for ex in examples}
            tau_m = values.pop() if len(values) == 1 and None not in values else 0.0
    if tau_m is None:
        tau_m = 0.0
    return tau_m, tau_M


def _cmd_gains(args, out):
    from .report import format_theorem24, format_theorem29

    graphs = _resolve(args.graphs)
    tau_m, tau_M = _sampling(args, graphs)
    options = dict(tau_m=tau_m, delta0=args.delta0, dimension=args.dimension,
                   formulas=args.formulas, omega_method=args.omega_method)
    if len(graphs) == 1:
        from .theorem24 import theorem24

        network, example = graphs[0]
        result = theorem24(network, tau_M, **options)
        text = None if args.json else format_theorem24(result, example)
    else:
        from .theorem29 import theorem29

        result = theorem29([net for net, _ in graphs], tau_M, **options)
        text = None if args.json else format_theorem29(result)
    tuned = None
    if args.tune and len(graphs) == 1:
        from .netcert import tune

        tuned = tune(graphs[0][0], tau_M, tau_m)
    if args.json:
        data = result.to_dict()
        if tuned is not None:
            data["tuned"] = tuned.as_dict()
        text = json.dumps(data, indent=2, allow_nan=False)
    elif tuned is not None:
        text += "\n\n" + _format_tune(tuned, tau_M)
    out.write(text + "\n")
    return 0


def _one_graph(spec):
    graphs = _resolve([spec])
    if len(graphs) != 1:
        raise InputError(f"{spec}: expected one graph, not a switching set")
    network = graphs[0][0]
    from .theorem24 import check_network

    check_network(network)
    return network


def _check_sampling(tau_m, tau_M):
    from ._validate import sampling_bounds

    return sampling_bounds(tau_m, tau_M)


def _format_certificate(c):
    g = c.gains
    lines = [f"synth certify: theta = {g['theta']:g}, lambda = {g['lambda']:g}, cbar = "
             f"{g['cbar']:g}, sampling intervals in [{c.tau_m:g}, {c.tau_M:g}] s, method "
             f"{c.method}",
             f"  {'CERTIFIED' if c.certified else 'NOT CERTIFIED'}: {c.status}"
             + (f" (verified margin {c.margin:.3g})" if c.margin is not None else "")]
    if c.decomposed:
        lines.append(f"  the loop is block-triangular: {len(c.components)} blocks (strongly "
                     "connected components) certified separately")
    if c.decay_rate is not None:
        lines.append(f"  certified decay rate: {c.decay_rate:.4g} 1/s")
    if c.tau_M_max is not None:
        lines.append(f"  largest certified tau_M: {c.tau_M_max:.4g} s")
    if c.delta0 is not None:
        ub = "none certified" if c.ultimate_bound is None else f"{c.ultimate_bound:.4g}"
        lines.append(f"  ultimate bound on sum_i ||e_i|| for ||u0|| <= {c.delta0:g}: {ub}")
    lines.append(f"  {c.solve_seconds:.2f} s")
    return "\n".join(lines)


def _cmd_certify(args, out):
    from .netcert import certify_network

    network = _one_graph(args.graph)
    tau_m, tau_M = _check_sampling(args.tau_m, args.tau_M)
    if args.delta0 is not None and args.delta0 < 0:
        raise InputError(f"delta0 must be >= 0, got {args.delta0!r}")
    cert = certify_network(network, args.theta, args.lam, args.cbar, tau_M, tau_m, args.method,
                           decay=args.decay, max_tau=args.max_tau_M, delta0=args.delta0,
                           decompose=not args.no_decompose)
    if args.json:
        out.write(json.dumps(cert.as_dict(), indent=2, allow_nan=False) + "\n")
    else:
        out.write(_format_certificate(cert) + "\n")
    return 0 if cert.certified else 3


def _format_tune(t, tau_M):
    g = t.gains
    return (f"Tuned gains (synth tune, certified decay rate at tau_M = {tau_M:g} s)\n"
            f"  theta = {g['theta']:.4g}, lambda = {g['lambda']:.4g}, cbar = {g['cbar']:.4g}: "
            f"decay rate {t.decay_rate:.4g} 1/s ({t.certificate.method} certificate, "
            f"margin {t.certificate.margin:.3g}); {len(t.evaluated)} candidates in "
            f"{t.seconds:.1f} s")


def _cmd_tune(args, out):
    from .netcert import tune

    network = _one_graph(args.graph)
    tau_m, tau_M = _check_sampling(args.tau_m, args.tau_M)
    result = tune(network, tau_M, tau_m, args.method, args.budget)
    if args.json:
        out.write(json.dumps(result.as_dict(), indent=2, allow_nan=False) + "\n")
    else:
        out.write(_format_tune(result, tau_M) + "\n")
    return 0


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
        out.write(json.dumps({"examples": rows, "sets": sets}, indent=2) + "\n")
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


def main(argv=None):
    """Run ``synth`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status."""
    args = get_parser().parse_args(argv)
    return run_main("synth", args.handler, args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
