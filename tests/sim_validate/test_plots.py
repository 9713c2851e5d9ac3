"""Figures of a simulation result: files written, PNGs valid, NaN/zero robustness, distances."""

import copy
import subprocess
import sys

import numpy as np
import pytest

from sim_validate.model import Gains
from sim_validate.plots import (
    FILE_NAMES,
    LOG_FLOOR,
    MAX_POINTS,
    plot_distances,
    plot_estimation_errors,
    plot_plane,
    plot_positions,
    plot_sampling_raster,
    plot_tracking_errors,
    write_all,
)
from sim_validate.plots.simulation import _decimate, _log_values
from sim_validate.scenario import Scenario, random_initial_state
from sim_validate.signals import Formation, LeaderInput
from sim_validate.simulate import simulate
from sim_validate.switching import SwitchingSignal
from synth.examples import load_example

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
BASIC = ["positions", "velocities", "tracking_errors", "estimation_errors", "sampling"]
PLANAR = BASIC + ["plane", "distances"]
#: Low resolution keeps the tests fast; the images are still > 100 px each way.
DPI = 40

HEXAGON = [[2, 0], [1, 3**0.5], [-1, 3**0.5], [-2, 0], [-1, -3**0.5], [1, -3**0.5]]


@pytest.fixture(scope="module")
def res_m1():
    """Figure 2.3, m = 1, sinusoidal leader, 5 s."""
    r, v = random_initial_state(10, 1, 3)
    return simulate(Scenario([load_example("thesis-fig-2.3")], Gains(13, 1.2, 1.0), 0.01, 0.1,
                             5.0, 0.01, [0.0], [5.0], LeaderInput.sinusoid(0.0625, 0.25), r, v,
                             seed=1))


@pytest.fixture(scope="module")
def res_m2():
    """Figure 3.2, m = 2, six followers in a hexagon around a resting leader, 5 s."""
    r, v = random_initial_state(6, 2, 4)
    return simulate(Scenario([load_example("thesis-fig-3.2")], Gains(11, 1.0, 1.0), 0.01, 0.13,
                             5.0, 0.01, [0.0, 0.0], [0.0, 0.0], LeaderInput.zero(), r, v,
                             seed=2, formation=Formation.constant(HEXAGON)))


@pytest.fixture(scope="module")
def res_switching():
    """The three graphs of Figure 2.16 under a given switching signal (NaN on inactive links)."""
    graphs = [load_example(f"thesis-fig-2.16-g{k}") for k in (1, 2, 3)]
    r, v = random_initial_state(graphs[0].N, 1, 5)
    return simulate(Scenario(graphs, Gains(13, 1.2, 1.0), 0.01, 0.1, 3.0, 0.01, [0.0], [1.0],
                             LeaderInput.zero(), r, v, seed=3,
                             switching=SwitchingSignal([0, 0.7, 1.5, 2.2], [0, 1, 2, 0])))


def check_png(path):
    """``path`` is a non-empty PNG that decodes to an image larger than 100 x 100."""
    import matplotlib.image

    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100, image.shape


def min_distance_numpy(result, include_leader=True):
    """Independent computation: all (K, n, n) distances, diagonal and NaN excluded."""
    r = result.r if include_leader else result.r[:, 1:]
    with np.errstate(invalid="ignore"):
        D = np.linalg.norm(r[:, :, None, :] - r[:, None, :, :], axis=3)
    D[:, np.arange(D.shape[1]), np.arange(D.shape[1])] = np.nan
    D[~np.isfinite(D)] = np.nan
    k = np.unravel_index(np.nanargmin(D), D.shape)[0]
    return np.nanmin(D), result.t[k]


# ---------------------------------------------------------------------- write_all
def test_write_all_m1_writes_the_basic_figures(res_m1, tmp_path):
    out = tmp_path / "figs" / "nested"  # created on demand
    paths = write_all(res_m1, out, prefix="run-", dpi=DPI)
    assert paths == [out / f"run-{FILE_NAMES[key]}" for key in BASIC]
    for path in paths:
        check_png(path)
    # plane and distances are for planar agents only
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in paths)


def test_write_all_m2_adds_plane_and_distances(res_m2, tmp_path):
    import matplotlib.image
    from matplotlib._pylab_helpers import Gcf

    before = Gcf.get_num_fig_managers()
    paths = write_all(res_m2, tmp_path, dpi=DPI)
    assert [p.name for p in paths] == [FILE_NAMES[key] for key in PLANAR]
    for path in paths:
        check_png(path)
    # 8.5 x 4.5 inches
    assert matplotlib.image.imread(paths[3]).shape[:2] == (4.5 * DPI, 8.5 * DPI)
    # each figure lives on its own Agg canvas: pyplot's figure manager never sees it, so
    # nothing is left open
    assert Gcf.get_num_fig_managers() == before


def test_import_is_lazy():
    code = "import sys, sim_validate.plots; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)


# ---------------------------------------------------------------------- robustness
def test_switching_result_with_nan_links(res_switching, tmp_path):
    assert np.isnan(res_switching.estimation_errors()).any()
    check_png(plot_estimation_errors(res_switching, tmp_path / "e.png", dpi=DPI))
    # the switching intervals are shaded; the window may cover the whole run
    check_png(plot_sampling_raster(res_switching, tmp_path / "s.png", t_max=3.0, dpi=DPI))


def test_diverged_result_with_nan_and_inf(res_m2, tmp_path):
    bad = copy.deepcopy(res_m2)
    bad.diverged_at = 3.0
    bad.r[300:, 2:4, :] = np.nan
    bad.v[300:, 4, 0] = np.inf
    bad.v[400:, 5, 1] = -np.inf
    bad.r_hat[:, 0, :] = np.nan  # a link that is never active
    bad.v_hat[250:] = 1e200
    paths = write_all(bad, tmp_path, dpi=DPI)
    assert len(paths) == len(PLANAR)
    for path in paths:
        check_png(path)


def test_all_nan_result(res_m2, tmp_path):
    # no finite value at all: the figures with special cases (log axes, final positions,
    # minimum) say so instead of failing
    bad = copy.deepcopy(res_m2)
    for name in ("r", "v", "r_hat", "v_hat"):
        getattr(bad, name)[:] = np.nan
    for plot in (plot_positions, plot_tracking_errors, plot_estimation_errors, plot_plane):
        check_png(plot(bad, tmp_path / f"{plot.__name__}.png", dpi=DPI))
    d, t = plot_distances(bad, tmp_path / "d.png", dpi=DPI)
    assert np.isnan(d) and np.isnan(t)
    check_png(tmp_path / "d.png")


def test_exact_zeros_on_log_axes(res_m2, tmp_path):
    # followers exactly on their slots and exact observers: every error is 0
    zero = copy.deepcopy(res_m2)
    zero.r[:, 1:] = zero.r[:, :1] + zero.f_r
    zero.v[:, 1:] = zero.v[:, :1] + zero.f_v
    senders = [j for _, j in zero.links]
    zero.r_hat[:] = zero.r[:, senders]
    zero.v_hat[:] = zero.v[:, senders]
    assert np.all(zero.tracking_errors() == 0) and np.all(zero.estimation_errors() == 0)
    check_png(plot_tracking_errors(zero, tmp_path / "t.png", dpi=DPI))
    check_png(plot_estimation_errors(zero, tmp_path / "e.png", dpi=DPI))


def test_log_values_clip_tiny_values_one_decade_below():
    values, level = _log_values([[0.0, 3e-5], [2.0, -1.0], [np.nan, np.inf]])
    # level is 10.0 ** -6 through libm's pow: 1e-6 to an ulp, not necessarily bit for bit
    assert level == pytest.approx(1e-6, rel=1e-15)
    # the clipped entries hold that very float, the others are untouched: exact
    assert np.array_equal(values[:2], [[level, 3e-5], [2.0, level]])
    assert np.isnan(values[2]).all()
    # all zero: drawn at the floor itself
    values, level = _log_values(np.zeros(4))
    assert level == LOG_FLOOR and np.all(values == LOG_FLOOR)
    # nothing to clip
    assert _log_values([1e-3, 1.0])[1] is None


def test_decimate_keeps_the_ends_and_the_cap():
    assert np.array_equal(_decimate(10), np.arange(10))
    idx = _decimate(6001)
    assert idx.size <= MAX_POINTS and idx[0] == 0 and idx[-1] == 6000
    assert np.all(np.diff(idx) > 0)
    assert _decimate(0).size == 0


# ---------------------------------------------------------------------- individual figures
def test_plane_needs_planar_agents(res_m1, tmp_path):
    with pytest.raises(ValueError, match=r"needs planar agents \(m = 2\), got m = 1"):
        plot_plane(res_m1, tmp_path / "plane.png")


def test_sampling_raster_rejects_a_bad_window(res_switching, tmp_path):
    with pytest.raises(ValueError, match="t_max must be a finite number > 0, got -1.0"):
        plot_sampling_raster(res_switching, tmp_path / "s.png", t_max=-1.0)


@pytest.mark.parametrize("name, include_leader",
                         [("res_m1", True), ("res_m2", True), ("res_m2", False)])
def test_min_distance_matches_numpy(name, include_leader, request, tmp_path):
    result = request.getfixturevalue(name)
    d, t = plot_distances(result, tmp_path / "d.png", include_leader=include_leader, dpi=DPI)
    d_ref, t_ref = min_distance_numpy(result, include_leader)
    assert d == pytest.approx(d_ref, rel=1e-12, abs=1e-15)
    # the instant is an output time itself (exact); which one could flip only on a near-tie,
    # but the next-closest instant of these runs is >= 2e-5 m farther, far above rounding
    assert t == t_ref


def test_min_distance_closed_form(res_m2, tmp_path):
    # seven agents on a circle of radius 10 (chord 2·10·sin(π/7) ≈ 8.68) at rest, except that
    # follower 3 comes within 0.25 of follower 5 at k0 and the leader within 0.1 of
    # follower 1 at k1
    res = copy.deepcopy(res_m2)
    k0, k1 = 123, 321
    assert res.t.size > k1
    angles = 2 * np.pi * np.arange(7) / 7
    ring = 10 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    res.r[:] = ring
    res.r[k0, 3] = ring[5] + [0.0, 0.25]
    res.r[k1, 0] = ring[1] + [0.06, 0.08]
    assert plot_distances(res, tmp_path / "d.png", dpi=DPI) == pytest.approx((0.1, res.t[k1]))
    assert plot_distances(res, tmp_path / "d.png", include_leader=False, dpi=DPI) \
        == pytest.approx((0.25, res.t[k0]))
    # NaN positions are skipped, not propagated: hiding follower 3 at k0 leaves the chord
    res.r[k0, 3] = np.nan
    res.r[k1] = ring
    d, t = plot_distances(res, tmp_path / "d.png", dpi=DPI)
    # every instant holds the same ring, so the distances tie bit for bit (same inputs, same
    # operations) and the first instant is reported: t is exact
    assert d == pytest.approx(20 * np.sin(np.pi / 7), rel=1e-12) and t == res.t[0]
