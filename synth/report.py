"""Human-readable reports of Theorem 24 and Theorem 29 results."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .constants import CONSTANT_NAMES
from .formulas import get_formula_set

if TYPE_CHECKING:
    from .design import DesignCard
    from .examples import Example
    from .theorem24 import Theorem24Result
    from .theorem29 import Theorem29Result

__all__ = ["format_theorem24", "format_theorem29", "format_number", "compare_thesis_gains",
           "format_design_card", "format_analytic_decay"]


def format_number(x: float | None, digits: int = 6) -> str:
    """``x`` with ``digits`` significant digits (``None`` prints as 'not established')."""
    if x is None:
        return "not established"
    x = float(x)
    if x == int(x) and abs(x) < 1e6:
        return str(int(x))
    return f"{x:.{digits}g}"


def _vector(values, per_line=5, digits=6):
    items = [format_number(v, digits) for v in values]
    lines = []
    for k in range(0, len(items), per_line):
        lines.append(", ".join(items[k:k + per_line]))
    if len(items) > 40:
        return f"[{', '.join(items[:10])}, ... ({len(items)} entries)]"
    return "[" + (",\n           ".join(lines)) + "]"


def _matrix(M):
    M = np.asarray(M)
    return "[" + ", ".join("[" + ", ".join(format_number(v) for v in row) + "]" for row in M) + "]"


def _graph_lines(summary, mmatrix=True):
    pinned = ", ".join(str(i) for i in summary["pinned"])
    tree = "yes" if summary["spanning_tree"] else "NO"
    lines = [
        f"Graph {summary['name']}: {summary['followers']} followers, {summary['edges']} edges, "
        f"leader -> follower{'s' if len(summary['pinned']) > 1 else ''} {pinned}",
        f"  directed spanning tree rooted at the leader (Assumption 19): {tree}",
    ]
    if mmatrix:
        lines.append("  H = L + B is a nonsingular M-matrix (Lemma 18): yes")
    return lines


def _formula_ref(formulas, name):
    return " ".join(get_formula_set(formulas)[name].refs)


def _constants_lines(values, formulas):
    lines = []
    names = list(CONSTANT_NAMES)
    width = max(len(n) for n in names)
    for n in names:
        lines.append(f"  {n:<{width}}  {_formula_ref(formulas, n):<8} = {format_number(values[n])}")
    return lines


def compare_thesis_gains(result: Theorem24Result, example: Example | None) -> list[str]:
    """Lines comparing the gains the thesis simulates with against the certified region."""
    if example is None or not example.gains:
        return []
    lines = ["", "Gains the thesis simulates with (for comparison)"]
    for g in example.gains:
        inside = result.is_admissible(g["theta"], g["lambda"], g["cbar"])
        v = result.values
        lines.append(
            f"  theta = {format_number(g['theta'])}, lambda = {format_number(g['lambda'])}, "
            f"cbar = {format_number(g['cbar'])}: "
            + ("inside the certified region" if inside else
               f"outside (theta/theta_max = {format_number(g['theta'] / v['theta_max'], 3)}, "
               f"lambda/lambda_max = {format_number(g['lambda'] / v['lambda_max'], 3)}, "
               f"cbar/cbar_min = {format_number(g['cbar'] / v['cbar_min'], 3)})")
        )
    return lines


def _omega_lines(omega, values, label="Omega"):
    lines = [
        f"{label} (Lemma 14; method {omega.method}; verified independently: "
        f"lambda_min(H^T Omega + Omega H) = {format_number(values['rho'])}, "
        f"{format_number(omega.margin, 3)} of its norm)",
        f"  omega     = {_vector(omega.omega)}",
        f"  rho (2.15) = {format_number(values['rho'])}, omega_max (2.13) = "
        f"{format_number(values['omega_max'])}, omega_min (2.14) = "
        f"{format_number(values['omega_min'])}",
        f"  h_max (2.16) = {format_number(values['h_max'])}, ||H||_2 = "
        f"{format_number(values['H_norm'])}",
    ]
    if omega.baseline and omega.gain is not None:
        lines.append(
            f"  shape and scale chosen to maximise epsilon*: {format_number(omega.objective, 4)} "
            f"against {format_number(omega.baseline['objective'], 4)} for the plain "
            f"{omega.baseline['method']} solution (x{format_number(omega.gain, 4)})"
        )
    return lines


def _matrix_lines(result):
    mats = result.matrices
    rejected = "; ".join(
        f"{_matrix(np.array(X.tolist(), dtype=float))}: {', '.join(r)}" for X, r in mats.rejected_Q
    )
    lines = [
        "Observer and controller matrices (exact, m = 1 blocks; the m-dimensional ones are "
        "these ⊗ I_m)",
        f"  P   (A.2) = {_matrix(np.array(mats.P_exact.tolist(), dtype=float))}   "
        f"K_o = P^-1 C^T = {_matrix(np.array(mats.K_o_exact.tolist(), dtype=float))}",
        f"  Q   (A.3) = {_matrix(np.array(mats.Q_exact.tolist(), dtype=float))}   "
        f"K_c = B^T Q    = {_matrix(np.array(mats.K_c_exact.tolist(), dtype=float))}",
    ]
    if rejected:
        lines.append(f"  other solutions of (A.3), rejected: {rejected}")
    return lines


def _established_line(result):
    """The verdict of the checked proof (:func:`synth.guarantees.verdict_line`)."""
    from .guarantees import verdict_line

    g = result.established
    tail = "" if g.established else "; the numbers above are printed for comparison only"
    return "  " + verdict_line(g) + tail


def _difference_lines(result):
    diffs = result.formula_differences()
    if not diffs:
        return []
    lines = ["", f"Formula set '{result.formulas}' differs from the thesis as printed in "
                 f"{len(diffs)} formula{'s' if len(diffs) > 1 else ''} (same Omega, same gains)"]
    for d in diffs:
        erratum = d["note"].split(":", 1)[0] if d["note"] else ""
        lines.append(f"  {d['name']} {' '.join(d['refs'])}: {format_number(d['value'])} "
                     f"(thesis: {format_number(d['other_value'])})"
                     + (f"  [{erratum}]" if erratum else ""))
    lines.append("  (errata: proofs-check --json lists each with its evidence)")
    return lines


def format_theorem24(result: Theorem24Result, example: Example | None = None,
                     header: str | None = None, guarantee_lines: Sequence[str] = ()) -> str:
    """The Theorem 24 report of ``synth gains`` for one graph.

    Parameters
    ----------
    header : str, optional
        First line (default: the ``--analytic-only`` title).
    guarantee_lines : sequence of str
        Extra lines after the guarantees of (2.23) (decay time, α; see
        :func:`format_analytic_decay`).
    """
    v = result.values
    f = result.formulas
    out = [header or f"synth gains: Theorem 24 (fixed topology), formula set '{f}'", ""]
    out += _graph_lines(result.network.summary())
    out.append(
        f"Sampling: tau_m = {format_number(result.tau_m)} s, tau_M = {format_number(result.tau_M)}"
        f" s; leader input bound delta0 = {format_number(result.delta0)}; dimension m = "
        f"{result.dimension}"
    )
    out.append("")
    out += _omega_lines(result.omega, v)
    out.append("")
    out += _matrix_lines(result)
    out += ["", f"Constants (Appendix A) at cbar = {format_number(v['cbar'])}"]
    out += _constants_lines(v, f)
    out += [
        f"  epsilon*    (Step 5)   = {format_number(v['epsilon_star'])}",
        f"  varrho      (Lemma 16) = {format_number(v['varrho'])}",
        f"  varrho_bar  (A.43)     = {format_number(v['varrho_bar'])}",
        f"  beta        (A.52)     = {format_number(v['beta'])}",
        "",
        "Admissible region (Theorem 24)",
        f"  cbar   >= cbar_min = omega_max/rho = {format_number(v['cbar_min'])}      (2.22)",
        f"  theta  <  theta_max = varrho_bar/tau_M = {format_number(v['theta_max'])}      (2.20)",
        f"  lambda <  epsilon* theta  (at most {format_number(v['lambda_max'])} at theta_max)"
        "      (2.21)",
        "",
        f"Recommended gains ({int(round((1 - result.gains['theta'] / v['theta_max']) * 100))} % "
        "inside each strict bound)",
        f"  theta = {format_number(result.gains['theta'])}, lambda = "
        f"{format_number(result.gains['lambda'])}, cbar = {format_number(result.gains['cbar'])}",
        "",
        "Guarantees (2.23): sum_i ||e_i(t)|| <= alpha exp(-lambda t / 8) + ultimate bound",
        f"  decay rate lambda/8 = {format_number(v['decay_rate'])} 1/s",
        f"  ultimate bound {get_formula_set(f)['ultimate_bound'].expression} = "
        f"{format_number(v['ultimate_bound'])}"
        + ("  (exponential consensus: delta0 = 0)" if result.delta0 == 0 else ""),
        *guarantee_lines,
        _established_line(result),
    ]
    out += _difference_lines(result)
    out += compare_thesis_gains(result, example)
    for note in result.notes:
        out.append(f"Note: {note}")
    return "\n".join(out)


def format_theorem29(result: Theorem29Result) -> str:
    """The report of ``synth gains`` for a switching set."""
    v = result.values
    f = result.formulas
    out = [f"synth gains: Theorem 29 (switching set of {len(result.networks)} graphs), "
           f"formula set '{f}'", ""]
    out.append(
        f"Sampling: tau_m = {format_number(result.tau_m)} s, tau_M = {format_number(result.tau_M)}"
        f" s; dimension m = {result.dimension}; leader input u0 = 0 assumed (Theorem 29)"
    )
    for net, om, g in zip(result.networks, result.omegas, result.per_graph):
        out.append("")
        out += _graph_lines(net.summary())
        out += ["  " + line for line in _omega_lines(om, g, label=f"Omega^{net.name}")]
        out.append(f"  epsilon* = {format_number(g['epsilon_star'])}, varrho_bar = "
                   f"{format_number(g['varrho_bar'])}, k1 = {format_number(g['k1'])}, k4 = "
                   f"{format_number(g['k4'])}, k5 = {format_number(g['k5'])}")
    out += [
        "",
        "P (A.2) = [[1, -1], [-1, 2]], Q (A.3) = [[1, 1], [1, 2]], K_o = [[2], [1]], "
        "K_c = [[1, 2]] (m = 1 blocks)",
        "",
        "Admissible region (Theorem 29)",
        f"  cbar   >= max_p omega_max^p / min_p rho^p = {format_number(v['cbar_min_switching'])}"
        "      (2.33)",
        f"  theta  <  varrho_bar/tau_M = {format_number(v['theta_max'])}      (2.31)",
        f"  lambda <  epsilon* theta with epsilon* = min_p epsilon*^p = "
        f"{format_number(v['epsilon_star'])} (at most {format_number(v['lambda_max'])})"
        "      (2.32)",
        "",
        "Recommended gains",
        f"  theta = {format_number(result.gains['theta'])}, lambda = "
        f"{format_number(result.gains['lambda'])}, cbar = {format_number(result.gains['cbar'])}",
        "",
        "Switching constants at these gains",
        f"  beta_bar (B.4) = {format_number(v['beta_bar'])}, beta = sqrt(beta_bar) (B.5) = "
        f"{format_number(v['beta_switch'])}",
        f"  Lemma 16: c (A.39) = {format_number(v['lemma16_c'])}, nu = "
        f"{format_number(v['lemma16_nu'])}, kappa = {format_number(v['lemma16_kappa'])}",
        f"  K (B.3) = {format_number(v['K_switch'])}",
        f"  average dwell time threshold (2.34): tau_a > "
        f"{get_formula_set(f)['adt_threshold'].expression} = "
        f"{format_number(v['adt_threshold'])} s",
        f"  dwell time needed by the proof: tau_d >= {format_number(v['dwell_time_min'])} s",
        f"  decay rate between switchings lambda/8 = {format_number(v['lam'] / 8)} 1/s",
    ]
    out.append(_established_line(result))
    out += _difference_lines(result)
    for note in result.notes:
        out.append(f"Note: {note}")
    return "\n".join(out)


def _rate(x):
    return "-" if x is None else f"{x:.4g} 1/s"


def _tau(x):
    return "-" if x is None else f"{x:.4g} s"


def format_design_card(card: DesignCard, analytic: Theorem24Result | None = None) -> str:
    """The first screen of ``synth gains``: certified usable gains, then the simulation check.

    Parameters
    ----------
    card : synth.design.DesignCard
    analytic : Theorem24Result, optional
        Only for the line that points to Theorem 24's section below.
    """
    net = card.network.summary()
    pinned = ", ".join(str(i) for i in net["pinned"])
    s = card.sampling
    out = [f"synth gains: certified gains for {net['name']} ({net['followers']} followers, "
           f"{net['edges']} edges, leader -> {pinned})",
           f"Sampling: {s.describe()}; every link sampled at its own instants, intervals in "
           f"[tau_m, tau_M]",
           "",
           f"Certified gains (sampled-data LMI certificates, method {card.method}, as "
           "'synth certify'; every LMI re-verified in numpy)"]
    header = (f"  {'':<12} {'theta':>9} {'lambda':>9} {'cbar':>8}  {'at tau_M':<13} "
              f"{'margin':>8}  {'decay rate':>12}  {'largest tau_M':>13}")
    out.append(header)
    for row in card.rows:
        c = row.certificate
        g = row.gains
        label = "thesis" if row.role == "thesis" else "tuned"
        if row is card.recommended:
            label += " *"
        verdict = "CERTIFIED" if c.certified else "not certified"
        margin = "-" if c.margin is None else f"{c.margin:.2g}"
        out.append(f"  {label:<12} {g['theta']:>9.4g} {g['lambda']:>9.4g} {g['cbar']:>8.4g}  "
                   f"{verdict:<13} {margin:>8}  {_rate(c.decay_rate):>12}  "
                   f"{_tau(c.tau_M_max):>13}")
    if not card.rows:
        out.append("  (no gain triple to certify: the example carries no thesis gains and the "
                   "tuner found none)")
    if card.tune is not None:
        out.append(f"  tuned: pattern search over {len(card.tune.evaluated)} candidates "
                   f"({card.tune.stopped}), maximising the certified decay rate ('synth tune')")
    elif card.tune_error:
        out.append(f"  tuner: {card.tune_error}")
    if card.recommended is not None:
        g = card.recommended.gains
        out += ["", f"Recommended (*): theta = {g['theta']:.4g}, lambda = {g['lambda']:.4g}, "
                    f"cbar = {g['cbar']:.4g} — certified decay rate "
                    f"{_rate(card.recommended.certificate.decay_rate)} for every sampling "
                    f"sequence with intervals up to {s.tau_M:g} s"]
    else:
        out += ["", "No certified gains: nothing on this card is guaranteed (exit status 3)"]
    v = card.validation
    out.append("")
    if v is None:
        out.append(f"Simulation check: {card.validation_note}")
    else:
        d = v["cascade_depth"]
        out += [f"Simulation check of the recommended gains ({v['runs']} seeded asynchronous "
                f"runs of {v['duration']:g} s, seed {v['seed']}; {v['initial_states']})",
                f"  measured decay rate of sum ||e_i||: worst {_rate(v['worst_measured_rate'])},"
                f" median {_rate(v['median_measured_rate'])}; certified "
                f"{_rate(v['certified_rate'])}"]
        if d > 1:
            out.append(f"  the certificate is a cascade of depth {d}: it claims decay at the "
                       f"certified rate up to a transient factor (1 + t)^{d - 1}; worst measured "
                       f"rate with that factor removed: {_rate(v['worst_adjusted_rate'])}")
        out.append(f"  {v['verdict']}")
    return "\n".join(out)


def format_analytic_decay(result: Theorem24Result, alpha: float | None = None,
                          alpha_note: str | None = None) -> list[str]:
    """Lines stating Theorem 24's decay rate as a time in seconds and years, and α of (2.23)."""
    from .design import decay_time

    rate = result.values["decay_rate"]
    lines = []
    dt = decay_time(rate)
    if dt is not None:
        lines.append(f"  time constant 8/lambda = {dt[0]:.3g} s = {dt[1]:.3g} years: an "
                     "analytic guarantee, not a design (use the certified gains above)")
    if alpha is not None:
        lines.append(f"  alpha (A.51) = {format_number(alpha, 4)} (largest over {alpha_note})")
    else:
        lines.append("  alpha (A.51) = (sqrt(V_c(0)) + eps^(3/2) theta^2 sqrt(V_o(0)) - k/sigma)"
                     " / (lambda l1): it depends on the initial tracking and estimation errors"
                     + (f" ({alpha_note})" if alpha_note else ""))
    return lines


def format_switching_certificate(cert, sampling_line):
    """The text report of ``synth certify`` on a switching set
    (:class:`synth.switched.SwitchingCertificate`)."""
    g = cert.gains
    lines = [f"synth certify: switching set of {len(cert.names)} graphs "
             f"({', '.join(cert.names)}), theta = {g['theta']:g}, lambda = {g['lambda']:g}, "
             f"cbar = {g['cbar']:g}, wirtinger functional per mode",
             f"  sampling: {sampling_line}; leader input u0 = 0 assumed (as Theorem 29)",
             f"  {'CERTIFIED' if cert.certified else 'NOT CERTIFIED'}: {cert.status}"]
    if not cert.certified:
        return "\n".join(lines)
    lines.append(f"  every mode decays at alpha = {cert.alpha:.4g} 1/s between switchings "
                 "(V' + 2 alpha V <= 0):")
    for mode in cert.per_mode:
        lines.append(f"    {mode['graph']}: {mode['rows']} LMI rows, verified margin "
                     f"{mode['lmi_margin']:.3g}")
    worst = max(cert.mu_pairs, key=cert.mu_pairs.get)
    lines.append(f"  jump bound at a switching (Assumption 27 restarts the new links' "
                 f"observers): mu = {cert.mu:.4g} (worst: {worst})")
    if cert.common:
        lines.append("  common functional: yes (mu <= 1): certified for every switching signal")
    else:
        lines.append(f"  average dwell time threshold tau_a* = ln(mu) / (2 alpha) = "
                     f"{cert.adt_threshold:.4g} s; dwell time threshold tau_d* = "
                     f"{cert.dwell_threshold:.4g} s")
        if cert.common_up_to_rounding:
            lines.append(f"  common functional (arbitrary switching): up to rounding only — mu - 1 "
                         f"= {cert.mu - 1:.2g} is the verification's allowance for rounding, "
                         "so a dwell time is still required, however short")
        else:
            lines.append("  common functional (arbitrary switching): not found (mu > 1)")
    lines.append(f"  transient: ||xi(t)|| <= sqrt(kappa mu^N0) exp(-(alpha - ln(mu)/(2 tau_a)) "
                 f"t) ||xi(0)||, kappa = {cert.kappa:.3g}")
    if cert.average_dwell is not None:
        if cert.decay_rate is None:
            lines.append(f"  tau_a = {cert.average_dwell:g} s is not above the threshold: no "
                         "decay rate certified")
        else:
            lines.append(f"  certified decay rate for tau_a = {cert.average_dwell:g} s: "
                         f"{cert.decay_rate:.4g} 1/s (alpha = {cert.decay_alpha:.4g}, mu = "
                         f"{cert.decay_mu:.4g})")
    return "\n".join(lines)


def format_attack(d):
    """The text report of ``synth attack`` (the dict of its ``--json``)."""
    g = d["gains"]
    pat = d["pattern"]
    gains = ("" if g is None else
             f", theta = {g['theta']:g}, lambda = {g['lambda']:g}, cbar = {g['cbar']:g}")
    lines = [f"synth attack: {d['graph']}{gains}",
             f"  sampling: tau_m = {d['tau_m']:g} s, tau_M = {d['tau_M']:g} s; cyclic schedules "
             f"searched: {d['evaluations']}"]
    verdict = "DESTABILISING" if d["destabilising"] else "decaying"
    lines.append(f"  worst growth rate found: {d['growth_rate']:.4g} 1/s ({verdict}; "
                 f"{pat['kind']}, cycle {pat['period']:.4g} s)")
    lines.append("  best per family: " + ", ".join(
        f"{kind} {rate:.4g}" for kind, rate in d["by_kind"].items()))
    if d["min_tau"] is not None:
        lines.append(f"  smallest destabilising tau_M found: {d['min_tau']:.4g} s "
                     f"({d['min_tau_note']})")
    if d["decay"] is not None:
        slowest = -d["growth_rate"]
        lines.append(f"  decay attack at rate {d['decay']:g} 1/s: slowest decay found "
                     f"{slowest:.4g} 1/s: " + ("REFUTED (a schedule decays slower)"
                                              if d["decay_refuted"] else "not refuted"))
    if d["schedule"] is not None:
        s = d["schedule"]
        lines.append(f"  schedule written to {s['path']} ({s['samples']} samples over "
                     f"{s['duration']:g} s; every link samples at t = 0)")
    return "\n".join(lines)


def format_loop_certificates(d):
    """The text report of ``synth certify --loop`` (the dict of its ``--json``)."""
    loop = d["loop"]
    lines = [f"synth certify --loop {loop['source']}: {loop['states']} states, {loop['inputs']} "
             f"input(s), {loop['clocks']} clock(s); A + BK "
             f"{'Hurwitz' if loop['closed_loop_hurwitz'] else 'NOT Hurwitz'}",
             f"  sampling: tau_m = {d['tau_m']:g} s, tau_M = {d['tau_M']:g} s"]
    for r in d["methods"]:
        if not r["applies"]:
            lines.append(f"  {r['method']:<10} does not apply: {r['reason']}")
            continue
        line = (f"  {r['method']:<10} "
                + (f"CERTIFIED (margin {r['margin']:.3g})" if r["certified"] else r["status"]))
        if "tau_M_max" in r:
            best = r["tau_M_max"]
            line += ("; largest certified tau_M: none" if best is None
                     else f"; largest certified tau_M: {best:.5g} s")
        lines.append(line)
    return "\n".join(lines)


def format_attack_range(d):
    """The text report of ``synth attack --range`` (the dict of its ``--json``)."""
    g = d["gains"]
    lines = [f"synth attack: {d['graph']}, theta = {g['theta']:g}, lambda = {g['lambda']:g}, "
             f"cbar = {g['cbar']:g}; tau_m = {d['tau_m']:g} s",
             "  tau_M (s)   worst growth rate found (1/s)   schedule"]
    lines += [f"  {r['tau_M']:<10.5g}  {r['growth_rate']:<+30.4g}  {r['kind']}"
              + ("  DESTABILISING" if r["destabilising"] else "") for r in d["range"]]
    return "\n".join(lines)
