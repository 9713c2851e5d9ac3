"""Whole-process cost and tightness of ``synth certify --max-tau-M`` from 10 to 1000 followers.

For every case the graph is written to a temporary graph file and the *whole* command

    synth certify GRAPH --theta T --lambda L --cbar C --tau-M S --method M
                  --max-tau-M --json --quiet

runs as a child process: the seconds are its wall time (interpreter start-up and imports
included) and the peak memory is its maximum resident set size, read from ``os.wait4`` for
that one child (the largest RSS of the child and of any descendant it waited for; not a sum).
The synchronous periodic limit of the same loop is computed in this process with
:func:`synth.certify.spectral.periodic_limit` (exact by modal reduction, on a grid refined to about
0.5 % of the limit): no sampling with intervals up to ``τ_M`` can be certified beyond it, so
``ratio = certified τ_M / periodic limit`` (at most 1) measures the conservatism.

Prints one table row per case, as soon as it finishes: name, followers N, follower-to-follower
edges, gains (θ, λ, c̄), the ``τ_M`` tested, whether it is certified there, the method used (the
JSON ``method``, block counts shortened to ``method:count``), the largest ``κ`` of the spectral
blocks, seconds, the child's CPU seconds (user + system; far below the wall time when other
processes compete for the cores), peak memory (MB), the largest certified ``τ_M``, the periodic
limit, their ratio, the target from the issue, and whether it is met (certified at the tested
``τ_M`` and the measurable part of the target holds).  The statuses of the cases not certified
follow the table, then one ``synth tune`` run on a 10-follower directed ring (seconds, peak
memory, tuned gains, certified decay rate).

Cases: random digraphs with cycles (:func:`_common.random_network`) and their undirected
versions (every edge in both directions, so H is symmetric) with N = 10, 100 and 1000, the
cyclic 30-follower network of ``bench_certify.py``, and the default example
``thesis-fig-2.3`` with ``--method auto`` against ``--method wirtinger``.

Run: python benchmarks/bench_certify_scaling.py [--skip-large] [--only NAME]

``--skip-large`` skips the N = 1000 cases (minutes each); ``--only NAME`` runs the cases whose
name contains NAME (e.g. ``n100``, ``fig``, ``tune``).
"""

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from _common import random_network

from synth.certify.spectral import block_data, periodic_limit
from synth.examples import load_example
from synth.graph import Network

#: Relative grid resolution of the periodic limit (grid step / limit), as the issue asks.
PERIODIC_RESOLUTION = 5e-3
#: Grid points of each coarse pass of the periodic limit.
COARSE_STEPS = 20
#: First coarse horizon (s): the loops here have periodic limits between 0.01 s and 1 s.
COARSE_HMAX = 2.0
#: Give up (report ``inf``) when no period below this (s) destabilises the loop.
HMAX_LIMIT = 1e3
#: Below this period (s) the loop is treated as unstable in continuous time (limit reported 0).
HMIN_LIMIT = 1e-6
#: ``ru_maxrss`` is in kilobytes on Linux; MB = 2**10 kB.
KB_PER_MB = 1024.0
#: Exit statuses of ``synth certify`` (its help: 0 certified, 3 not certified).
EXIT_CERTIFIED, EXIT_NOT_CERTIFIED = 0, 3
#: The tested interval for the random networks (s): the issue's value for N = 10, kept for the
#: larger networks so that the rows compare.
TAU_RANDOM = 0.01
#: The issue's targets: whole-process seconds and peak memory (MB).
SECONDS_10, SECONDS_100, SECONDS_1000 = 10.0, 60.0, 15 * 60.0
MB_100, MB_1000 = 4 * 1024.0, 8 * 1024.0
#: Target ratio certified / periodic limit for the 10-follower digraphs.
RATIO_10 = 0.6
#: Largest certified τ_M of the default example (13, 1.2, 1) that ``auto`` must not fall below.
FIG23_TAU = 0.1355
#: Seconds within which ``synth tune`` must return certified gains on the ring.
TUNE_SECONDS = 60.0
#: The name ``--only`` matches for the ``synth tune`` run.
TUNE_NAME = "tune-ring10"


# ------------------------------------------------------------------------------ the networks
def undirected(net, name):
    """``net`` with every edge in both directions (unit weights, same pinning): H symmetric."""
    pairs = set()
    for j, i, _ in net.edges:
        pairs.add((j - 1, i - 1))
        pairs.add((i - 1, j - 1))
    senders, receivers = zip(*sorted(pairs))
    return Network(senders, receivers, np.ones(len(senders)), net.pinning, name=name)


def cyclic30():
    """The "random-cyclic-30" network of ``bench_certify.py`` (its ``n30()``, rebuilt here).

    ``random_network(30, 2, seed=3)`` with unit weights and every fifth follower pinned (in
    addition to its own pinned followers).
    """
    base = random_network(30, edges_per_follower=2, seed=3)
    pins = np.zeros(base.N)
    pins[::5] = 1.0  # every fifth follower (see bench_certify.n30 for why)
    pins[base.pinning > 0] = 1.0
    return Network([j - 1 for j, i, _ in base.edges], [i - 1 for j, i, _ in base.edges],
                   np.ones(base.n_edges), pins, name="random-cyclic-30")


def ring(N):
    """Directed ring ``i -> i+1 (mod N)`` with follower 1 pinned."""
    senders = list(range(N))
    receivers = [(k + 1) % N for k in range(N)]
    pins = np.zeros(N)
    pins[0] = 1.0
    return Network(senders, receivers, np.ones(N), pins, name=f"ring-{N}")


def degree_gains(net, theta=8.0, lam=0.8):
    """``(θ, λ, 1 / max_i H_ii)`` for the large networks.

    ``H_ii`` is follower i's in-degree plus its pinning, and the consensus eigenvalues ``μ`` of
    H lie in Gershgorin discs reaching ``2 max_i H_ii``.  With ``c̄ = 1`` the fast modes of the
    high-degree followers destabilise (8, 0.8, 1): on ``random_network(100, 3, 1)`` the slowest
    consensus mode is at -0.03 1/s and its undirected version is unstable (+0.68 1/s).  With
    ``c̄ = 1 / max_i H_ii`` every ``c̄ μ`` stays below about 2, where (8, 0.8) is stable with a
    synchronous periodic limit near 0.6 s, far beyond the tested ``τ_M`` of 0.01 s.
    """
    return theta, lam, 1.0 / float(np.max(np.diag(net.H)))


# ---------------------------------------------------------------------------------- the cases
@dataclass
class Case:
    """One ``synth certify`` run and its target."""

    name: str
    network: Network
    gains: tuple
    tau_M: float
    target: str
    graph: str | None = None  # an embedded example name instead of a temporary file
    method: str = "auto"
    large: bool = False
    max_seconds: float | None = None
    max_mb: float | None = None
    min_ratio: float | None = None
    min_tau: float | None = None
    not_below: str | None = None  # the name of a case whose certified τ_M this one must reach


def cases():
    """The cases of the issue, in order."""
    out = []
    # N = 10, 2N edges, (8, 0.8, 1) at 0.01 s.  Seeds 0 and 3: strongly connected blocks of 5
    # and 8 followers (48 and 70 loop states), both certified with the spectral method by auto.
    for seed in (0, 3):
        out.append(Case(f"n10-cyclic-s{seed}", random_network(10, 2, seed), (8.0, 0.8, 1.0),
                        TAU_RANDOM, "<=10 s, ratio>=0.6", max_seconds=SECONDS_10,
                        min_ratio=RATIO_10))
    # undirected with the same number of directed edges (~2N): random_network(10, 1, seed)
    # symmetrised, as random_network(100, 1.5, 1) is for N = 100; symmetrising the 2N-edge
    # digraph instead gives ~3.4N edges and a loop barely stable at (8, 0.8, 1)
    for seed in (0, 3):
        out.append(Case(f"n10-undirected-s{seed}",
                        undirected(random_network(10, 1, seed), f"random-10-undirected-s{seed}"),
                        (8.0, 0.8, 1.0), TAU_RANDOM, "<=10 s, ratio>=0.6",
                        max_seconds=SECONDS_10, min_ratio=RATIO_10))
    out.append(Case("n30-cyclic", cyclic30(), (8.0, 0.4, 0.5), 0.05, "<=10 s",
                    max_seconds=SECONDS_10))
    for N, large, seconds, mb in ((100, False, SECONDS_100, MB_100),
                                  (1000, True, SECONDS_1000, MB_1000)):
        target = f"<={seconds / 60:g} min, <={mb / 1024:g} GB"
        directed = random_network(N, 3, 1)
        undirected_net = undirected(random_network(N, 1.5, 1), f"random-{N}-undirected")
        for label, net in (("cyclic", directed), ("undirected", undirected_net)):
            out.append(Case(f"n{N}-{label}", net, degree_gains(net), TAU_RANDOM, target,
                            large=large, max_seconds=seconds, max_mb=mb))
    fig = load_example("thesis-fig-2.3")
    out.append(Case("fig2.3-wirtinger", fig, (13.0, 1.2, 1.0), 0.1, "reference for auto",
                    graph="thesis-fig-2.3", method="wirtinger"))
    out.append(Case("fig2.3-auto", fig, (13.0, 1.2, 1.0), 0.1,
                    f"tau>={FIG23_TAU:g}, >=wirtinger", graph="thesis-fig-2.3",
                    min_tau=FIG23_TAU, not_below="fig2.3-wirtinger"))
    return out


# ------------------------------------------------------------------------- running a child
def synth_command():
    """The ``synth`` console script next to this interpreter, else ``python -m synth.cli``."""
    script = Path(sys.executable).with_name("synth")
    if script.exists():
        return [str(script)]
    found = shutil.which("synth")
    return [found] if found else [sys.executable, "-m", "synth.cli"]


@dataclass
class Run:
    """A finished child process: exit status, output, wall time, CPU time and peak RSS."""

    argv: list
    returncode: int
    stdout: str
    stderr: str
    seconds: float
    peak_mb: float
    cpu_seconds: float = 0.0


def run_child(argv, workdir):
    """Run ``argv`` to completion; wall time and the child's own ``ru_maxrss`` (``os.wait4``).

    Output goes to files, not pipes, so that a large JSON cannot block the child while this
    process waits for it.
    """
    out_path, err_path = Path(workdir) / "stdout.txt", Path(workdir) / "stderr.txt"
    with open(out_path, "w") as out, open(err_path, "w") as err:
        start = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL)
        _, status, usage = os.wait4(proc.pid, 0)
        seconds = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    return Run(argv, proc.returncode, out_path.read_text(), err_path.read_text(), seconds,
               usage.ru_maxrss / KB_PER_MB, usage.ru_utime + usage.ru_stime)


def _last_line(text):
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1] if lines else ""


def _first_line(text):
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[0] if lines else ""


def parse_certify_text(text):
    """The fields of ``synth certify``'s text report (used only when ``--json`` fails)."""
    method = re.search(r"method (.+)$", text, re.M)
    verdict = re.search(r"^\s*(NOT CERTIFIED|CERTIFIED): (.*)$", text, re.M)
    tau = re.search(r"largest certified tau_M: ([0-9.eE+-]+) s", text)
    return {"certified": bool(verdict and verdict.group(1) == "CERTIFIED"),
            "status": verdict.group(2).strip() if verdict else "",
            "method": method.group(1).strip() if method else "?",
            "tau_M_max": float(tau.group(1)) if tau else None, "components": []}


@dataclass
class Result:
    """What one case gave."""

    case: Case
    run: Run | None = None
    data: dict = field(default_factory=dict)
    error: str = ""
    note: str = ""
    periodic: float | None = None


def certify_case(case, workdir):
    """Run ``synth certify`` for ``case``; parse its JSON (or, if that fails, its text)."""
    theta, lam, cbar = case.gains
    graph = case.graph
    if graph is None:
        graph = str(Path(workdir) / f"{case.name}.json")
        Path(graph).write_text(json.dumps(case.network.to_dict()))
    argv = synth_command() + ["certify", graph, "--theta", repr(theta), "--lambda", repr(lam),
                              "--cbar", repr(cbar), "--tau-M", repr(case.tau_M), "--method",
                              case.method, "--max-tau-M"]
    result = Result(case)
    run = run_child(argv + ["--json", "--quiet"], workdir)
    result.run = run
    if run.returncode in (EXIT_CERTIFIED, EXIT_NOT_CERTIFIED):
        try:
            result.data = json.loads(run.stdout)
            return result
        except json.JSONDecodeError as e:
            failure = f"unreadable JSON ({e})"
    else:
        failure = f"exit {run.returncode}: {_first_line(run.stderr)}"
    # --json failed: say so, and take the values from the text report of a second run
    text_run = run_child(argv + ["--quiet"], workdir)
    if text_run.returncode in (EXIT_CERTIFIED, EXIT_NOT_CERTIFIED):
        result.run = text_run
        result.data = parse_certify_text(text_run.stdout)
        result.note = (f"--json failed after {run.seconds:.1f} s (cpu {run.cpu_seconds:.1f} s), "
                       f"{run.peak_mb:.0f} MB ({failure}); values, seconds and memory from a "
                       "second run without --json")
    else:
        result.error = failure
        result.note = f"also without --json: exit {text_run.returncode}: " \
                      f"{_last_line(text_run.stderr)}"
    return result


# -------------------------------------------------------------------- the periodic reference
def periodic_reference(network, theta, lam, cbar):
    """The synchronous periodic limit of the loop to about :data:`PERIODIC_RESOLUTION`.

    Coarse passes of :func:`synth.certify.spectral.periodic_limit` (:data:`COARSE_STEPS` points)
    find the first unstable grid period ``h1``, widening the horizon while none is unstable and
    zooming in while ``h1`` is the first grid point; then one pass up to ``h1`` with a step of
    ``PERIODIC_RESOLUTION`` times the bracket's lower end.  Like the library function, it
    reports the first unstable period of a grid starting near 0 (no stability pocket is
    skipped at the final resolution).

    Returns
    -------
    float
        The first unstable period (s) of the final grid; ``inf`` if none up to
        :data:`HMAX_LIMIT`, 0 if unstable below :data:`HMIN_LIMIT` (continuous time).
    """
    block = block_data(network, range(network.N))
    hmax = COARSE_HMAX
    h1 = periodic_limit(block, theta, lam, cbar, hmax, COARSE_STEPS)
    while math.isinf(h1):
        hmax *= COARSE_STEPS
        if hmax > HMAX_LIMIT:
            return math.inf
        h1 = periodic_limit(block, theta, lam, cbar, hmax, COARSE_STEPS)
    while h1 <= hmax / COARSE_STEPS:  # the first grid point: zoom into (0, h1]
        hmax = h1
        if hmax < HMIN_LIMIT:
            return 0.0
        h1 = periodic_limit(block, theta, lam, cbar, hmax, COARSE_STEPS)
    lower = h1 - hmax / COARSE_STEPS  # stable there; the limit is in (lower, h1]
    steps = math.ceil(h1 / (PERIODIC_RESOLUTION * lower))
    return periodic_limit(block, theta, lam, cbar, h1, steps)


# --------------------------------------------------------------------------------- printing
#: (header, width) of the table's columns; ASCII headers, so that the widths line up.
COLUMNS = [("case", 18), ("N", 5), ("edges", 6), ("theta,lam,cbar", 16), ("tau_M", 5),
           ("cert", 4), ("method", 30), ("kappa", 7), ("s", 6), ("cpu s", 6), ("MB", 5),
           ("tau_M max", 9), ("periodic", 8), ("ratio", 5), ("target", 24), ("met", 3)]


def _row(values):
    return "  ".join(f"{v:<{w}}" if k in (0, 3, 5, 6, 14, 15) else f"{v:>{w}}"
                     for k, (v, (_, w)) in enumerate(zip(values, COLUMNS))).rstrip()


def short_method(label):
    """``auto (spectral for 1 block(s), wirtinger for 5 block(s))`` -> ``auto (spectral:1,
    wirtinger:5)``."""
    return re.sub(r" for (\d+) block\(s\)", r":\1", label)


def kappa_max(data):
    """The largest ``κ`` of the spectral components (None when there is none)."""
    kappas = [c.get("kappa") for c in data.get("components", [])
              if c.get("method") == "spectral" and c.get("kappa") is not None]
    return max(kappas) if kappas else None


def _fmt(x, spec=".4g"):
    if x is None:
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return format(x, spec)


def verdict(result, by_name):
    """``"yes"`` when the case is certified at its ``τ_M`` and the measurable part of its
    target holds, ``"NO"`` otherwise, ``"-"`` for a case without a target (a reference)."""
    case, data, run = result.case, result.data, result.run
    if result.error:
        return "NO"
    checks = [bool(data.get("certified"))]
    if case.max_seconds is not None:
        checks.append(run.seconds <= case.max_seconds)
    if case.max_mb is not None:
        checks.append(run.peak_mb <= case.max_mb)
    tau = data.get("tau_M_max") or 0.0
    if case.min_ratio is not None:
        checks.append(bool(result.periodic) and tau / result.periodic >= case.min_ratio)
    if case.min_tau is not None:
        checks.append(tau >= case.min_tau)
    if case.not_below is not None and case.not_below in by_name:
        checks.append(tau >= (by_name[case.not_below].data.get("tau_M_max") or 0.0))
    return "-" if len(checks) == 1 else ("yes" if all(checks) else "NO")


def format_result(result, by_name):
    """One table row."""
    case, data, run = result.case, result.data, result.run
    gains = "{:g}, {:g}, {:.3g}".format(*case.gains)
    tau = data.get("tau_M_max")
    ratio = (tau / result.periodic if tau is not None and result.periodic
             and math.isfinite(result.periodic) else None)
    if result.error:
        cert, method = "ERR", "error (see below)"
    else:
        cert = "yes" if data.get("certified") else "no"
        method = short_method(str(data.get("method", "?")))
    return _row([case.name, case.network.N, case.network.n_edges, gains, f"{case.tau_M:g}",
                 cert, method, _fmt(kappa_max(data), ".3g"), _fmt(run.seconds, ".1f"),
                 _fmt(run.cpu_seconds, ".1f"), _fmt(run.peak_mb, ".0f"), _fmt(tau),
                 _fmt(result.periodic), _fmt(ratio, ".2f"),
                 case.target, verdict(result, by_name)])


# ------------------------------------------------------------------------------ synth tune
def tune_ring(workdir, N=10, tau_M=0.05, budget=8):
    """``synth tune`` on a directed ring: seconds, peak memory, gains and decay rate."""
    net = ring(N)
    graph = Path(workdir) / f"ring-{N}.json"
    graph.write_text(json.dumps(net.to_dict()))
    jobs = os.cpu_count() or 1
    argv = synth_command() + ["tune", str(graph), "--tau-M", repr(tau_M), "--budget",
                              str(budget), "--jobs", str(jobs)]
    head = (f"synth tune on a directed ring (N = {N}, follower 1 pinned), tau_M = {tau_M:g} s, "
            f"--budget {budget} --jobs {jobs} (target: certified gains within "
            f"{TUNE_SECONDS:g} s)")
    run = run_child(argv + ["--json", "--quiet"], workdir)
    note = ""
    if run.returncode == EXIT_CERTIFIED:
        try:
            data = json.loads(run.stdout)
            g = data["gains"]
            gains = (g["theta"], g["lambda"], g["cbar"])
            rate, method = data["decay_rate"], data["certificate"]["method"]
            stopped = data.get("stopped", "?")
        except (json.JSONDecodeError, KeyError) as e:
            data, failure = None, f"unreadable JSON ({e})"
    else:
        data, failure = None, f"exit {run.returncode}: {_first_line(run.stderr)}"
    if data is None:
        text_run = run_child(argv + ["--quiet"], workdir)
        found = re.search(r"theta = ([0-9.eE+-]+), lambda = ([0-9.eE+-]+), cbar = "
                          r"([0-9.eE+-]+): decay rate ([0-9.eE+-]+) 1/s \((.+?) certificate.*"
                          r"stopped by (.+)$", text_run.stdout, re.S | re.M)
        if text_run.returncode != EXIT_CERTIFIED or not found:
            return [head, f"  no certified gains ({failure}; without --json: exit "
                    f"{text_run.returncode}: {_last_line(text_run.stderr)}) after "
                    f"{run.seconds:.1f} s: target NOT met"]
        gains = tuple(float(found.group(k)) for k in (1, 2, 3))
        rate, method, stopped = float(found.group(4)), found.group(5), found.group(6).strip()
        run = text_run
        note = f"  (--json failed: {failure}; values, seconds and memory from a second run)"
    met = "yes" if run.seconds <= TUNE_SECONDS else "NO"
    lines = [head, f"  {run.seconds:.1f} s, peak {run.peak_mb:.0f} MB (largest process); gains "
             f"(theta, lambda, cbar) = ({gains[0]:.4g}, {gains[1]:.4g}, {gains[2]:.4g}); "
             f"certified decay rate {rate:.4g} 1/s ({short_method(method)}); stopped by "
             f"{stopped}; target met: {met}"]
    return lines + ([note] if note else [])


# ----------------------------------------------------------------------------- synth gains
#: The issue's ``synth gains`` cases: (name, network, τ_M, seconds target).
def gains_cases():
    """Graphs a user brings: a random 15-follower digraph with cycles (an 11-follower strongly
    connected block), a directed 12-ring with one pin, a 5 x 5 undirected grid pinned at a
    corner (all at τ_M = 0.05 s, target 60 s), and a random 100-follower digraph at 0.02 s
    (target 10 min)."""
    return [("gains-random15", random_network(15, 2, 1), 0.05, 60.0),
            ("gains-ring12", ring(12), 0.05, 60.0),
            ("gains-grid5x5", grid(5), 0.05, 60.0),
            ("gains-random100", random_network(100, 3, 1), 0.02, 600.0)]


def grid(k):
    """The k x k undirected grid (every edge both ways), follower 1 (a corner) pinned."""
    senders, receivers = [], []
    for r in range(k):
        for c in range(k):
            for dr, dc in ((0, 1), (1, 0)):
                if r + dr < k and c + dc < k:
                    a, b = r * k + c, (r + dr) * k + c + dc
                    senders += [a, b]
                    receivers += [b, a]
    pins = np.zeros(k * k)
    pins[0] = 1.0
    return Network(senders, receivers, np.ones(len(senders)), pins, name=f"grid-{k}x{k}")


def gains_case(name, network, tau_M, seconds, workdir):
    """``synth gains GRAPH --tau-M S --json``: seconds, memory, the recommended gains, their
    certified rate and the simulation check's verdict."""
    graph = Path(workdir) / f"{name}.json"
    graph.write_text(json.dumps(network.to_dict()))
    run = run_child(synth_command() + ["gains", str(graph), "--tau-M", repr(tau_M), "--json",
                                       "--quiet"], workdir)
    head = f"{name:<16} N = {network.N:<4} tau_M = {tau_M:g} s"
    try:
        data = json.loads(run.stdout)
    except json.JSONDecodeError:
        return (f"{head}: exit {run.returncode} after {run.seconds:.1f} s: "
                f"{_first_line(run.stderr)} (target: certified gains within {seconds:g} s)")
    cert = data.get("certified")
    if not cert:
        return (f"{head}: no certified gains, exit {run.returncode}, {run.seconds:.1f} s "
                f"(target: certified gains within {seconds:g} s): NOT met")
    g, sim = cert["gains"], cert.get("simulation") or {}
    met = run.returncode == 0 and run.seconds <= seconds
    return (f"{head}: ({g['theta']:.4g}, {g['lambda']:.4g}, {g['cbar']:.4g}) certified rate "
            f"{cert['decay_rate']:.4g} 1/s, largest tau_M {_fmt(cert.get('tau_M_max'))} s; "
            f"simulation {sim.get('verdict', '-')[:4]} over {_fmt(sim.get('duration'))} s; "
            f"exit {run.returncode}, {run.seconds:.1f} s, {run.peak_mb:.0f} MB "
            f"(target {seconds:g} s): {'met' if met else 'NOT met'}")


# ------------------------------------------------------------------------------------- main
def main(argv=None):
    """Run the cases; print the table, the statuses of failures, and the tune run."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-large", action="store_true", help="skip the N = 1000 cases")
    parser.add_argument("--only", metavar="NAME", help="run only cases whose name contains NAME"
                        " ('tune' for the synth tune run)")
    args = parser.parse_args(argv)
    selected = [c for c in cases() if not (args.skip_large and c.large)
                and (args.only is None or args.only in c.name)]
    run_tune = args.only is None or args.only in TUNE_NAME
    if not selected and not run_tune and not any(args.only in c[0] for c in gains_cases()):
        names = ", ".join(c.name for c in cases())
        parser.error(f"no case matches {args.only!r} (cases: {names}, {TUNE_NAME})")
    by_name, notes = {}, []
    with tempfile.TemporaryDirectory(prefix="bench-certify-scaling-") as workdir:
        if selected:
            print(f"synth certify --max-tau-M --json as a child process ({synth_command()[0]});"
                  f" periodic limit in-process to {PERIODIC_RESOLUTION:.1%} resolution")
            print(_row([name for name, _ in COLUMNS]))
            print(_row(["-" * w for _, w in COLUMNS]))
        for case in selected:
            result = certify_case(case, workdir)
            result.periodic = periodic_reference(case.network, *case.gains)
            by_name[case.name] = result
            print(format_result(result, by_name), flush=True)
            if result.error:
                notes.append(f"{case.name}: error: {result.error}")
            elif not result.data.get("certified"):
                notes.append(f"{case.name}: not certified at tau_M = {case.tau_M:g} s: "
                             f"{result.data.get('status', '')}")
            if result.note:
                notes.append(f"{case.name}: {result.note}")
        if notes:
            print()
            print("\n".join(notes))
        if run_tune:
            print()
            print("\n".join(tune_ring(workdir)))
        run_gains(args, workdir)
    return 0


def run_gains(args, workdir):
    """The ``synth gains`` cases that ``--only`` selects (``--skip-large``: N < 100 only)."""
    chosen = [c for c in gains_cases() if (args.only is None or args.only in c[0])
              and not (args.skip_large and c[1].N >= 100)]
    if chosen:
        print()
        print("synth gains GRAPH --tau-M S --json as a child process (the main job)")
    for name, network, tau_M, seconds in chosen:
        print(gains_case(name, network, tau_M, seconds, workdir), flush=True)


if __name__ == "__main__":
    sys.exit(main())
