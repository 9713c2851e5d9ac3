"""The output files of ``sim-validate run`` (issue #10): atomic writes, a manifest that lets a
re-run remove its stale outputs, no success summary for a failed run, byte-identical seeded
outputs (timings in ``timing.json`` only), progress and ``--quiet``.

Each test is named after the bug it pins down and fails on the code before the fix.
"""

import csv
import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_runner import run_cli

from sim_validate.cli import main
from sim_validate.result import SimulationResult
from sim_validate.scenario import parse_scenario
from sim_validate.simulate import simulate

SHORT = ("name: short\ngraph: thesis-fig-2.3\ngains: {theta: 13, lambda: 1.2, cbar: 1}\n"
         "sampling: {tau_m: 0.01, tau_M: 0.1, seed: 1}\n"
         "leader: {r0: [0], v0: [5], input: {kind: sinusoid, amplitude: 0.0625, "
         "frequency: 0.25}}\ninitial: {seed: 3}\nduration: 2\noutput_dt: 0.05\n")
FIGURES = {"positions.png", "velocities.png", "tracking_errors.png", "estimation_errors.png",
           "sampling.png"}


def run(capsys, *argv):
    return run_cli(main, capsys, *argv)


def temp_files(*folders):
    """Temporary files of synth.fileio (prefix .tmp-) left in ``folders``."""
    return [p for folder in folders if Path(folder).is_dir()
            for p in Path(folder).rglob(".tmp-*")]


@pytest.fixture
def short(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(SHORT)
    return path


@pytest.fixture(scope="module")
def short_result():
    import yaml

    return simulate(parse_scenario(yaml.safe_load(SHORT), source="short.yaml"))


# ------------------------------------------------------------------ 1. atomic writes
class _FailingWriter:
    """``csv.writer`` that raises after ``limit`` rows (a failure in the middle of a file)."""

    def __init__(self, real, fh, exc, limit=20):
        self._writer = real(fh)
        self._exc = exc
        self._rows = 0
        self._limit = limit

    def writerow(self, row):
        self._rows += 1
        if self._rows > self._limit:
            raise self._exc
        return self._writer.writerow(row)


def _robot_result():
    from sim_validate.robots import simulate_robots
    from sim_validate.robots.examples import load_robot_scenario

    return simulate_robots(load_robot_scenario("thesis-sec-4.10-triangle-static",
                                               duration=1.0))


@pytest.mark.parametrize("exc", [RuntimeError("injected"), KeyboardInterrupt()],
                         ids=["error", "ctrl-c"])
@pytest.mark.parametrize("kind", ["double-integrator", "robot"])
def test_trajectory_csv_interrupted_mid_write_leaves_no_file(tmp_path, monkeypatch,
                                                             short_result, kind, exc):
    """Regression: Ctrl-C during --trajectory left a truncated CSV (t = 47.5 of 60 s)."""
    result = short_result if kind == "double-integrator" else _robot_result()
    real = csv.writer
    monkeypatch.setattr(csv, "writer", lambda fh: _FailingWriter(real, fh, exc))
    target = tmp_path / "traj.csv"
    with pytest.raises(type(exc)):
        result.write_trajectory_csv(target)
    assert not target.exists() and temp_files(tmp_path) == []
    # an existing file is kept as it was
    target.write_text("old\n")
    with pytest.raises(type(exc)):
        result.write_trajectory_csv(target)
    assert target.read_text() == "old\n" and temp_files(tmp_path) == []


def test_png_interrupted_mid_write_leaves_no_file(tmp_path, monkeypatch, short_result):
    """A figure whose drawing fails half-way leaves no PNG and no temporary file."""
    from matplotlib.figure import Figure

    from sim_validate.plots import plot_positions

    def broken_savefig(self, fname, **kwargs):
        partial = b"\x89PNG\r\n\x1a\n half a figure"
        if hasattr(fname, "write"):
            fname.write(partial)
        else:
            Path(fname).write_bytes(partial)
        raise RuntimeError("injected while drawing")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(RuntimeError, match="injected"):
        plot_positions(short_result, tmp_path / "positions.png")
    assert list(tmp_path.iterdir()) == []


def test_schedule_csv_failing_at_flush_leaves_no_file(tmp_path, monkeypatch, short_result):
    """A schedule CSV that cannot be flushed to disk (disk full) leaves no file."""
    from sim_validate.exceptions import ScheduleError

    def no_space(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(ScheduleError, match="No space left on device"):
        short_result.schedule.to_csv(tmp_path / "schedule.csv")
    assert list(tmp_path.iterdir()) == []


def test_run_failing_in_a_figure_publishes_nothing(capsys, tmp_path, monkeypatch, short):
    """A run that fails while drawing leaves the folder exactly as the previous run left it
    (and no trajectory, no summary of its own)."""
    out, traj = tmp_path / "o", tmp_path / "traj.csv"
    assert run(capsys, "run", short, "--out", out, "--trajectory", traj)[0] == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    before_traj = traj.read_bytes()
    import sim_validate.plots.simulation

    def broken(*args, **kwargs):
        raise RuntimeError("injected in the sampling raster")

    monkeypatch.setattr(sim_validate.plots.simulation, "plot_sampling_raster", broken)
    code, _, err = run(capsys, "run", short, "--out", out, "--trajectory", traj, "--seed", "7")
    assert code == 1 and "injected in the sampling raster" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert traj.read_bytes() == before_traj and temp_files(tmp_path) == []
    # into a new folder: nothing at all
    code, _, _ = run(capsys, "run", short, "--out", tmp_path / "new", "--trajectory",
                     tmp_path / "new.csv")
    assert code == 1 and list((tmp_path / "new").iterdir()) == []
    assert not (tmp_path / "new.csv").exists()


def _console_script():
    exe = Path(sys.executable).parent / "sim-validate"
    if not exe.exists():
        pytest.skip(f"no console script {exe} (install the package)")
    return exe


def test_sigint_during_trajectory_leaves_no_truncated_csv(tmp_path):
    """Real signal: SIGINT while the trajectory is being written -> exit 130, and X.csv does
    not exist or is complete; no temporary file remains."""
    duration = 200.0  # 20001 instants x 11 agents: the CSV takes about a second to write
    traj = tmp_path / "X.csv"
    proc = subprocess.Popen([str(_console_script()), "run", "thesis-fig-2.8", "--trajectory",
                             str(traj), "--no-plots", "--out", str(tmp_path / "o"),
                             "--duration", str(duration)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not (temp_files(tmp_path) or traj.exists()):  # the CSV is under way
            assert proc.poll() is None, "the run ended before the trajectory was written"
            assert time.monotonic() < deadline, "the trajectory was never started"
            time.sleep(0.005)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert "interrupted (SIGINT)" in err.decode()
    if traj.exists():  # the signal came after the file was complete
        rows = traj.read_text().splitlines()
        assert len(rows) == 1 + 20001 * 11 and rows[-1].startswith(f"{duration!r},10,")
    assert temp_files(tmp_path) == []
    assert not (tmp_path / "o" / "summary.json").exists()


# ------------------------------------------------------------------ 2. manifest
def _manifest(out):
    return json.loads((out / "manifest.json").read_text())


def test_rerun_without_plots_removes_the_old_figures(capsys, tmp_path, short):
    """Regression: a re-run with --no-plots into the same --out left the old figures beside
    the new summary.  The manifest lists exactly the files present, with sizes and hashes;
    a file of the user's in the folder is left alone."""
    out = tmp_path / "o"
    assert run(capsys, "run", short, "--out", out)[0] == 0
    assert FIGURES <= {p.name for p in out.iterdir()}
    (out / "notes.txt").write_text("mine\n")
    assert run(capsys, "run", short, "--out", out, "--no-plots")[0] == 0
    present = {p.name for p in out.iterdir()}
    assert not any(name.endswith(".png") for name in present)
    assert present == {"summary.json", "timing.json", "manifest.json", "notes.txt"}
    manifest = _manifest(out)
    listed = {e["path"] for e in manifest["files"]}
    assert listed == present - {"manifest.json", "notes.txt"}
    for entry in manifest["files"]:
        data = (out / entry["path"]).read_bytes()
        if entry.get("deterministic", True):
            assert entry["bytes"] == len(data)
            assert entry["sha256"] == hashlib.sha256(data).hexdigest()
    assert manifest["scenario"] == "short" and manifest["options"]["plots"] is False
    assert (out / "notes.txt").read_text() == "mine\n"


def test_rerun_keeps_a_listed_file_the_user_changed(capsys, tmp_path, short):
    out = tmp_path / "o"
    assert run(capsys, "run", short, "--out", out)[0] == 0
    with open(out / "positions.png", "ab") as fh:
        fh.write(b"annotated by hand")
    code, _, err = run(capsys, "run", short, "--out", out, "--no-plots")
    assert code == 0 and "kept" in err and "positions.png" in err
    assert {p.name for p in out.glob("*.png")} == {"positions.png"}
    assert "positions.png" not in {e["path"] for e in _manifest(out)["files"]}


def test_folder_with_outputs_but_no_manifest_is_refused(capsys, tmp_path, short):
    """Outputs of unknown origin (an older version's run) are neither mixed with nor deleted:
    exit 2, one line, nothing touched."""
    out = tmp_path / "o"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "positions.png").write_bytes(b"old")
    code, _, err = run(capsys, "run", short, "--out", out, "--no-plots")
    assert code == 2 and err.count("\n") == 1
    assert "summary.json" in err and "no manifest.json" in err
    assert sorted(p.name for p in out.iterdir()) == ["positions.png", "summary.json"]
    assert (out / "summary.json").read_text() == "{}"


def test_trajectory_inside_the_folder_is_listed_and_removed_when_stale(capsys, tmp_path,
                                                                       short):
    out = tmp_path / "o"
    out.mkdir()
    assert run(capsys, "run", short, "--out", out, "--no-plots", "--trajectory",
               out / "traj.csv")[0] == 0
    assert "traj.csv" in {e["path"] for e in _manifest(out)["files"]}
    assert run(capsys, "run", short, "--out", out, "--no-plots")[0] == 0
    assert not (out / "traj.csv").exists()


# ------------------------------------------------------------------ 3. no false success
def test_unwritable_trajectory_is_bad_input_and_writes_no_summary(capsys, tmp_path, short):
    """Regression: a failed trajectory write still wrote summary.json."""
    out = tmp_path / "o"
    target = tmp_path / "no-such-folder" / "X.csv"
    code, stdout, err = run(capsys, "run", short, "--out", out, "--trajectory", target)
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and str(target) in err
    assert not (out / "summary.json").exists() and not (out / "manifest.json").exists()


def test_trajectory_failing_mid_write_publishes_nothing(capsys, tmp_path, monkeypatch, short):
    """The disk fills up while the trajectory is written: exit 2 naming the file, no summary,
    no manifest, no figure, no trajectory, no temporary file."""
    def failing(self, target):
        if hasattr(target, "write"):
            target.write("t,agent,r1,v1\r\n0.0,0,0.0,5.0\r\n")
        else:
            Path(target).write_text("t,agent,r1,v1\n0.0,0,0.0,5.0\n")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(SimulationResult, "write_trajectory_csv", failing)
    out, traj = tmp_path / "o", tmp_path / "X.csv"
    code, _, err = run(capsys, "run", short, "--out", out, "--trajectory", traj)
    assert code == 2 and err.count("\n") == 1
    assert "X.csv" in err and "No space left on device" in err
    assert not traj.exists() and temp_files(tmp_path) == []
    assert not out.exists() or list(out.iterdir()) == []


# ------------------------------------------------------------------ 9. reproducible outputs
@pytest.mark.parametrize("scenario, extra", [
    ("short", []),
    ("thesis-sec-4.10-triangle-static", ["--duration", "2"]),
])
def test_seeded_runs_are_byte_identical(capsys, tmp_path, short, scenario, extra):
    """Regression: summary.json and --json differed between identical runs by ``seconds``.
    summary.json, the trajectory, manifest.json and --json are byte for byte identical; the
    timings are in timing.json, listed as non-deterministic."""
    spec = short if scenario == "short" else scenario
    argv = ["run", spec, "--seed", "5", "--out", tmp_path / "o", "--trajectory",
            tmp_path / "traj.csv", "--json", *extra]
    outputs = []
    for _ in range(2):
        code, out, _ = run(capsys, *argv)
        assert code == 0
        outputs.append({"stdout": out.encode(),
                        **{name: (tmp_path / "o" / name).read_bytes()
                           for name in ("summary.json", "manifest.json")},
                        "traj.csv": (tmp_path / "traj.csv").read_bytes()})
    assert outputs[0] == outputs[1]
    summary = json.loads(outputs[0]["summary.json"])
    assert "seconds" not in summary and "seconds" not in json.loads(outputs[0]["stdout"])
    timing = json.loads((tmp_path / "o" / "timing.json").read_text())
    assert timing["seconds"]["total"] > 0
    entries = {e["path"]: e for e in json.loads(outputs[0]["manifest.json"])["files"]}
    assert entries["timing.json"] == {"path": "timing.json", "deterministic": False}
    assert entries["../traj.csv"]["sha256"] == hashlib.sha256(outputs[0]["traj.csv"]).hexdigest()


# ------------------------------------------------------------------ 10. progress, --quiet
def test_run_accepts_quiet_and_draws_nothing_off_a_terminal(capsys, tmp_path, short):
    code, out, err = run(capsys, "run", short, "--out", tmp_path / "o", "--no-plots", "-q")
    assert code == 0 and err == "" and "sim-validate run: short" in out
    code, _, err = run(capsys, "run", short, "--out", tmp_path / "o", "--no-plots")
    assert code == 0 and err == ""  # stderr is not a terminal here


def test_progress_is_drawn_on_a_terminal_unless_quiet(capsys, tmp_path, monkeypatch, short):
    import synth.progress

    monkeypatch.setattr(synth.progress, "is_terminal", lambda stream=None: True)
    code, out, err = run(capsys, "run", short, "--out", tmp_path / "o", "--no-plots")
    assert code == 0 and "sim-validate run" in err and "simulate" in err
    assert "sim-validate run: simulate " in err  # the timings, on stderr only
    assert "simulate 0." not in out and "seconds" not in out
    code, _, err = run(capsys, "run", short, "--out", tmp_path / "o", "--no-plots", "--quiet")
    assert code == 0 and err == ""
