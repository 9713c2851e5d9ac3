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

import argparse
import json
import math
import os
import sys

from . import __version__
from .exceptions import EXIT_INPUT, InputError, SynthError

__all__ = ["get_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are a single line (no usage dump)."""

    def error(self, message):
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def _finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1: {text!r}")
    return value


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
    gains.set_defaults(handler=_cmd_gains)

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
    if args.json:
        text = json.dumps(result.to_dict(), indent=2, allow_nan=False)
    out.write(text + "\n")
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
    parser = get_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args, sys.stdout)
    except SynthError as exc:
        print(f"synth {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # e.g. piped into head
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("synth: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an unexpected bug: one line unless SYNTH_DEBUG is set
        if os.environ.get("SYNTH_DEBUG"):
            raise
        print(f"synth {args.command}: internal error: {type(exc).__name__}: {exc} "
              "(set SYNTH_DEBUG=1 for a traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
