"""``proofs-check`` as a command: its progress line, ``--quiet``, an unusable evidence folder,
atomic evidence files and strict JSON."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from proofs_check import registry
from proofs_check.cli import main
from proofs_check.context import Context, check_evidence_dir
from synth.fileio import TEMP_PREFIX

#: A selection that runs in about a second: the single numeric check of (A.13).
SMALL = "(A.13)"


@pytest.fixture
def run_with_stderr(run_on_terminal):
    """Run ``proofs-check ARGS`` in a child; stderr is a pseudo-terminal when ``tty``, else a
    pipe.  Returns ``(exit status, stdout bytes, stderr bytes)``."""

    def run(args, cwd, tty):
        command = [sys.executable, "-m", "proofs_check.cli", *args]
        if not tty:
            proc = subprocess.run(command, cwd=cwd, stdin=subprocess.DEVNULL,
                                  capture_output=True, timeout=300)
            return proc.returncode, proc.stdout, proc.stderr
        code, out, err = run_on_terminal(command, timeout=300, cwd=cwd)
        return code, out.encode(), err.encode()

    return run


def test_progress_line_on_a_terminal(tmp_path, run_with_stderr):
    code, out, err = run_with_stderr(["--only", SMALL, "--evidence", str(tmp_path / "ev")],
                                      tmp_path, tty=True)
    assert code == 0, err
    assert b"A.13" in out and b"verified" in out
    # the bar: what is done, the count over the selection, the id of the current check
    assert b"proofs-check" in err and b"1/1" in err and b"A.13" in err and b"check" in err
    assert b"\r" in err  # drawn in place, not as lines of a log


@pytest.mark.parametrize("tty, extra", [(True, ["--quiet"]), (False, [])],
                         ids=["terminal-quiet", "pipe"])
def test_no_progress_when_quiet_or_not_a_terminal(tmp_path, tty, extra, run_with_stderr):
    code, out, err = run_with_stderr(["--only", SMALL, "--evidence", str(tmp_path / "ev"),
                                       *extra], tmp_path, tty=tty)
    assert code == 0, err
    assert b"A.13" in out
    assert err == b""


def test_uncreatable_evidence_folder_is_refused_up_front(tmp_path, capsys):
    # root can write through any permission bits, so make the folder impossible instead: its
    # parent is a regular file
    (tmp_path / "afile").write_text("not a folder\n")
    bad = tmp_path / "afile" / "evidence"
    registry.select()  # import the checks first: the timing below is of the refusal only
    start = time.perf_counter()
    code = main(["--evidence", str(bad)])  # every check: minutes if it were not refused
    elapsed = time.perf_counter() - start
    captured = capsys.readouterr()
    assert code == 2
    assert elapsed < 5.0
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and lines[0].startswith("proofs-check: ")
    assert not bad.exists()


def test_evidence_folder_is_created_and_left_clean(tmp_path):
    folder = tmp_path / "a" / "b"
    check_evidence_dir(folder)
    assert folder.is_dir() and list(folder.iterdir()) == []  # the probe file is removed


def test_evidence_file_is_complete_and_no_temporary_remains(tmp_path):
    ctx = Context(evidence_dir=tmp_path, examples=5)
    t = np.linspace(0.0, 1.0, 1001)
    path = ctx.save_evidence("trial", t=t, r=np.sin(t))
    with np.load(path) as data:
        # read back from the file just written from these arrays: bit-identical
        assert np.array_equal(data["t"], t) and np.array_equal(data["r"], np.sin(t))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trial.npz"]


def test_interrupted_evidence_write_leaves_old_file_and_no_temporary(tmp_path, monkeypatch):
    ctx = Context(evidence_dir=tmp_path, examples=5)
    path = ctx.save_evidence("trial", t=np.arange(3.0))

    def torn(fh, **arrays):
        fh.write(b"PK\x03\x04 half a zip")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", torn)
    with pytest.raises(KeyboardInterrupt):
        ctx.save_evidence("trial", t=np.arange(5.0))
    with np.load(path) as data:
        assert data["t"].tolist() == [0.0, 1.0, 2.0]  # the old file, untouched
    assert not any(p.name.startswith(TEMP_PREFIX) for p in tmp_path.iterdir())


def test_json_is_strict_with_a_non_finite_value(monkeypatch, capsys, tmp_path):
    def unbounded(ctx):
        return registry.CheckResult(registry.VERIFIED, "ratio unbounded", value=float("inf"))

    registry._load()
    monkeypatch.setitem(registry.CHECKS, "zz-inf",
                        registry.Check("zz-inf", ("(Z.2)",), "numeric", unbounded))
    assert main(["--only", "zz-inf", "--json", "--evidence", str(tmp_path)]) == 0

    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    out = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert out["checks"][0]["value"] == "inf"
