"""``synth sweep`` (issue 15): grids, the two campaigns, the periodic limit and the map.

Asserted:

* grid parsing: lists, ranges, log ranges; every bad input (empty grid, LO >= HI, fewer than 2
  points, non-numeric, non-positive, a missing axis without a default, τ_M not above τ_m, a
  resume folder of another sweep) is one line on stderr and exit 2 through ``synth.cli.main``,
  with nothing written;
* a 3 x 3 sweep in this process and on a local cluster of two workers: byte-identical tables,
  summary and figures; nothing NaN or infinite in them;
* soundness: with the screen off, every certified point lies below the synchronous periodic
  limit of its gains (a certificate for τ_M covers periodic sampling at every h <= τ_M), its
  periodic sampling at τ_M is stable by an independent monodromy, and the screen never drops a
  certificate;
* the periodic limit of (13, 1.2, 1) on Figure 2.3 against an independent recomputation
  (bisection on the spectral radius of the whole loop's exact monodromy, built with expm);
* ``--resume``: other parameters refused with nothing changed; an interrupted sweep finished
  with the same bytes.
"""

import csv
import json
import math

import numpy as np
import pytest
from cli_runner import run_cli
from scipy.linalg import expm

from synth.certify.loop import consensus_loop
from synth.cli import main
from synth.exceptions import InputError
from synth.stability_map import plot_stability_map
from synth.sweep import (
    AXES,
    GAIN_COLUMNS,
    PERIODIC_RTOL,
    POINT_COLUMNS,
    SUMMARY_FILE,
    map_axes,
    network_periodic_limit,
    parse_axis,
    resolve_target,
    run_sweep,
    sweep_spec,
)

GRID = {"theta": "8,13,20", "tau_M": "0.05,0.12,0.25"}
FILES = ("manifest.json", "rows.csv", "results.csv", "stability-map.png", "stability-map.svg",
         SUMMARY_FILE, "gains/manifest.json", "gains/rows.csv", "gains/results.csv")


def snapshot(folder):
    """Every file under ``folder``: relative path -> (bytes, mtime)."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


# ------------------------------------------------------------------------------------ grids
@pytest.mark.parametrize("text, values, spacing", [
    ("1,2,3", (1.0, 2.0, 3.0), "list"),
    (" 0.5 ", (0.5,), "list"),
    ("0.05:0.2:4", (0.05, 0.1, 0.15000000000000002, 0.2), "linear"),
    ("1:100:3log", (1.0, 10.0, 100.0), "log"),
    ("2:8:2LOG", (2.0, 8.0), "log"),
])
def test_parse_axis(text, values, spacing):
    axis = parse_axis(text, "--theta")
    assert axis.values == values and axis.spacing == spacing and axis.name == "theta"


@pytest.mark.parametrize("option, text, match", [
    ("--theta", "", "empty grid"),
    ("--theta", "1,,2", "empty item"),
    ("--theta", "5:1:4", "LO must be below HI"),
    ("--theta", "2:2:4", "LO must be below HI"),
    ("--lambda", "1:5:1", "at least 2 points"),
    ("--cbar", "1:5:xlog", "not an integer"),
    ("--theta", "1,abc", "'abc' is not a number"),
    ("--theta", "1:nan:3", "not a finite number"),
    ("--tau-M", "0.1,-0.2", "values must be > 0"),
    ("--cbar", "0", "values must be > 0"),
    ("--theta", "1,2,1", "repeated"),
    ("--theta", "1:2", "a range is LO:HI:N"),
])
def test_bad_grids_exit_2_with_one_line(capsys, tmp_path, option, text, match):
    out = tmp_path / "new"
    code, stdout, err = run_cli(main, capsys, "sweep", option, text, "--jobs", "1", "--out",
                                out)
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and option in err and match in err, err
    assert not out.exists()


def test_missing_and_conflicting_inputs(capsys, tmp_path):
    graph = tmp_path / "g.json"
    graph.write_text(json.dumps({"followers": 2, "edges": [[1, 2]], "leader": [1]}))
    cases = [
        (["sweep", graph, "--theta", "5", "--lambda", "1", "--tau-M", "0.1"],
         "carries no gains: give --cbar"),
        (["sweep", graph, "--theta", "5", "--lambda", "1", "--cbar", "1"],
         "carries no tau_M: give --tau-M"),
        (["sweep", "--tau-M", "0.005,0.05"], "0.005 s is not above tau_m = 0.01 s"),
        (["sweep", "--x", "theta", "--y", "theta"], "both 'theta'"),
        (["sweep", "--out", tmp_path / "a", "--resume", tmp_path / "b"], "not both"),
        (["sweep", "--resume", tmp_path / "none"], "no sweep there"),
        (["sweep", "thesis-fig-2.16"], "switching set"),
    ]
    for argv, match in cases:
        code, stdout, err = run_cli(main, capsys, *argv)
        assert code == 2 and stdout == "" and err.count("\n") == 1 and match in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"]


def test_map_axes_defaults():
    axes = {a: parse_axis(t, "--" + a) for a, t in
            (("theta", "1"), ("lambda", "1,2"), ("cbar", "1"), ("tau_M", "0.1,0.2"))}
    assert map_axes(axes) == ("lambda", "tau_M")
    axes["lambda"] = parse_axis("1", "--lambda")
    assert map_axes(axes) == ("tau_M", "theta")
    assert map_axes(axes, y="cbar") == ("tau_M", "cbar")
    with pytest.raises(InputError, match="--x 'gamma'"):
        map_axes(axes, x="gamma")


def test_scenario_file_defaults(tmp_path):
    """A scenario's graph, gains and sampling bounds, as ``sim-validate`` reads them."""
    from sim_validate.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text("graph: thesis-fig-2.3\ngains: {theta: 8, lambda: 0.8, cbar: 1.5}\n"
                    "sampling: {tau_m: 0.02, tau_M: 0.07, seed: 1}\nduration: 1\n"
                    "output_dt: 0.1\nleader: {r0: [0], v0: [0], input: {kind: zero}}\n"
                    "initial: {seed: 1}\n")
    target = resolve_target(path)
    scenario = load_scenario(path)
    assert target.defaults == {"theta": scenario.gains.theta, "lambda": scenario.gains.lam,
                               "cbar": scenario.gains.cbar, "tau_M": scenario.tau_M}
    assert target.tau_m == scenario.tau_m and target.network.N == 10


# --------------------------------------------------------------------------- a small sweep
@pytest.fixture(scope="module")
def spec():
    return sweep_spec(resolve_target(None), GRID, runs=2)


@pytest.fixture(scope="module")
def folders(spec, tmp_path_factory):
    """The same 3 x 3 sweep in this process and on a local cluster of two workers."""
    here, dask = tmp_path_factory.mktemp("jobs1"), tmp_path_factory.mktemp("jobs2")
    results = run_sweep(spec, jobs=1, directory=here), run_sweep(spec, jobs=2, directory=dask)
    return here, dask, results


def test_engines_give_the_same_bytes(folders):
    here, dask, (r1, r2) = folders
    for name in FILES:
        if not name.endswith("rows.csv"):   # rows.csv: in the order the tasks finished
            assert (here / name).read_bytes() == (dask / name).read_bytes(), name
    assert r1.as_dict(points=True) == r2.as_dict(points=True)
    assert (here / "stability-map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (here / "stability-map.svg").read_bytes()[:1000]


def test_table_columns_and_no_nan(folders, spec):
    here = folders[0]
    lines = (here / "results.csv").read_text().splitlines()
    assert lines[0] == ",".join(c.name for c in POINT_COLUMNS)
    assert len(lines) == 1 + spec.n_points == 10
    for name, columns in (("results.csv", POINT_COLUMNS), ("gains/results.csv", GAIN_COLUMNS)):
        for fields in list(csv.reader((here / name).open()))[1:]:
            for column, text in zip(columns, fields, strict=True):
                if column.kind == "float" and text:
                    assert math.isfinite(float(text)), (name, column.name, text)
    summary = json.loads((here / SUMMARY_FILE).read_text(),
                         parse_constant=lambda c: pytest.fail(f"{c} in sweep.json"))
    rows = folders[2][0].points.values()
    assert summary["points"] == 9 and summary["certified"] == sum(r["certified"] for r in rows)
    assert summary["certified"] >= 3     # tau_M = 0.05 s is certified at every theta
    for r in rows:
        assert r["runs"] == 2 and r["failed_runs"] is not None and r["diverged_runs"] is not None
        assert (r["decay_rate"] is not None) == r["certified"]
        if r["certified"]:
            assert r["validation_passed"] is True and r["margin"] > 0


def test_cli_prints_the_table_and_writes_nothing(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(main, capsys, "sweep", "--theta", "13", "--tau-M", "0.05,0.25",
                             "--jobs", "1", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert [r["certified"] for r in data["rows"]] == [True, False]
    assert data["rows"][1]["method"] == "screen" and data["map"] == {"x": "tau_M",
                                                                     "y": "theta"}
    assert list(tmp_path.iterdir()) == []
    code, out, _ = run_cli(main, capsys, "sweep", "--theta", "13", "--tau-M", "0.25",
                           "--jobs", "1")
    assert code == 3 and "0 certified" in out   # nothing certified: exit 3


# ------------------------------------------------------------------------------- soundness
def _exact_limit(network, theta, lam, cbar, step=0.005, hmax=1.0):
    """Independent recomputation: the first h at which the exact monodromy of synchronous
    periodic sampling of the whole loop, ``[e^{M h}]_{ξξ}`` (every z reset to 0 at each
    instant), has spectral radius >= 1 — a scan, then bisection to 1e-9."""
    system = consensus_loop(network, theta, lam, cbar, structure="full")
    M, n = system.flow, system.n

    def radius(h):
        return max(abs(np.linalg.eigvals(expm(M * h)[:n, :n])))

    lo = 0.0
    for h in np.arange(step, hmax, step):
        if radius(h) >= 1:
            hi = h
            break
        lo = h
    else:
        return math.inf, radius
    while hi - lo > 1e-9:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if radius(mid) < 1 else (lo, mid)
    return hi, radius


def test_periodic_limit_against_an_independent_monodromy(fig23):
    exact, _ = _exact_limit(fig23, 13.0, 1.2, 1.0)
    h = network_periodic_limit(fig23, 13.0, 1.2, 1.0)
    assert 0.19 < exact <= h <= exact * (1 + PERIODIC_RTOL) + 1e-9


def test_certified_points_lie_below_the_periodic_limit(folders, fig23):
    """With the screen off every point gets its LMI: the certified ones lie below their
    periodic limit and their periodic sampling at tau_M is stable (independent monodromy);
    the screen changes no verdict."""
    unscreened = run_sweep(sweep_spec(resolve_target(None), GRID, screen=False), jobs=1)
    screened = folders[2][0]
    assert any(r["periodic_ratio"] >= 1 for r in unscreened.points.values())
    radii = {}
    for k, r in unscreened.points.items():
        assert r["certified"] == screened.points[k]["certified"]
        if r["certified"]:
            assert r["tau_M"] < r["periodic_limit"]
            gains = (r["theta"], r["lambda"], r["cbar"])
            if gains not in radii:
                radii[gains] = _exact_limit(fig23, *gains)[1]
            assert radii[gains](r["tau_M"]) < 1
        if screened.points[k]["method"] == "screen":
            assert not r["certified"] and r["periodic_ratio"] >= 1


# ----------------------------------------------------------------------------------- resume
def test_resume_with_other_parameters_is_refused(folders, capsys):
    here = folders[0]
    before = snapshot(here)
    for extra in (["--theta", "8,13,21", "--tau-M", GRID["tau_M"], "--validate", "2"],
                  ["--theta", GRID["theta"], "--tau-M", GRID["tau_M"]],          # no runs
                  ["--theta", GRID["theta"], "--tau-M", GRID["tau_M"], "--validate", "2",
                   "--method", "spectral"]):
        code, out, err = run_cli(main, capsys, "sweep", *extra, "--jobs", "1", "--resume", here)
        assert code == 2 and out == "" and err.count("\n") == 1, err
        assert "a different campaign (parameters" in err and "nothing was changed" in err
    code, _, err = run_cli(main, capsys, "sweep", "--theta", "1", "--out", here)
    assert code == 2 and "not empty" in err
    assert snapshot(here) == before


def test_interrupted_sweep_resumes_to_the_same_bytes(folders, spec, tmp_path):
    here = folders[0]
    for name in FILES:
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes((here / name).read_bytes())
    rows = (tmp_path / "rows.csv").read_text().splitlines(keepends=True)
    (tmp_path / "rows.csv").write_text("".join(rows[:5]) + rows[5][:17])   # a torn last line
    for name in ("results.csv", "stability-map.png", "stability-map.svg", SUMMARY_FILE):
        (tmp_path / name).unlink()
    run_sweep(spec, jobs=1, directory=tmp_path, resume=True)
    for name in ("results.csv", "stability-map.png", "stability-map.svg", SUMMARY_FILE):
        assert (tmp_path / name).read_bytes() == (here / name).read_bytes(), name


# ---------------------------------------------------------------------------------- the map
def test_map_of_two_gains_with_panels(tmp_path):
    """Synthetic rows: two gains on the map, one panel per tau_M (the border of the region
    beyond the periodic limit), failures and a contradicted certificate drawn."""
    rows = []
    for k, (theta, lam, tau) in enumerate(np.ndindex(3, 2, 2)):
        certified = theta + lam > 1 and tau == 0
        rows.append({"point": k, "theta": 5.0 + theta, "lambda": 0.5 + lam, "cbar": 1.0,
                     "tau_M": 0.1 + 0.1 * tau, "certified": certified,
                     "decay_rate": 0.1 * theta if certified else None,
                     "periodic_ratio": 0.5 + 0.4 * theta + 0.3 * tau, "tau_M_max": None,
                     "attack_tau": None, "runs": 3, "failed_runs": int(theta == 2),
                     "validation_passed": (theta != 2) if certified else None})
    png, svg = plot_stability_map(rows, tmp_path / "m.png", x="theta", y="lambda",
                                  title="synthetic", fixed={"cbar": 1.0}, runs=3)
    assert png.stat().st_size > 10_000 and svg.stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.png", "m.svg"]


def test_axes_are_the_product_in_order(spec):
    points = spec.points()
    assert len(points) == spec.n_points == 9 and [p[0] for p in points] == list(range(9))
    assert [p[2] for p in points[:3]] == [8.0] * 3 and [p[5] for p in points[:3]] == \
        [0.05, 0.12, 0.25]
    assert set(AXES) == set(spec.axes)
