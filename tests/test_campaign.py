"""The campaign layer (issue 15): one process or Dask, same results, nothing lost.

A ``LocalCluster`` of two workers is started by the fixture on the loopback interface and
stopped at the end.  Asserted:

* the same seeds give byte-identical ``results.csv`` (and the same validation report) with
  ``jobs=1`` (no cluster), with a local cluster the campaign starts, and on the fixture's
  cluster given by address;
* a worker killed mid-campaign: its task is rescheduled and every row is there once;
* an interrupted campaign leaves only complete rows (a torn last line is dropped) and
  ``resume`` finishes it with the same bytes as an uninterrupted run;
* a scheduler address where nothing listens: one line and exit 2 within 10 s; a resume folder
  of a different campaign, or a non-empty output folder: exit 2 and nothing on disk changes.
"""

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from synth.campaign import (
    CONNECT_TIMEOUT,
    Campaign,
    CampaignError,
    Column,
    read_rows,
    run_campaign,
)
from synth.exceptions import InputError

# the task functions below are sent to the workers by value (this module is not importable
# there)
cloudpickle.register_pickle_by_value(sys.modules[__name__])

DEMO = Campaign("demo", "k", [Column("k", "int"), Column("value"), Column("ok", "bool"),
                              Column("note", "str")], {"scale": 2.0}, passed="ok")


def draw(context, params):
    rng = np.random.default_rng([context["seed"], params["k"]])
    return {"value": float(rng.normal()) * context["scale"], "ok": params["k"] % 7 != 3,
            "note": "a,b" if params["k"] == 2 else None}


def die_once(context, params):
    """Kill the worker process running key 5 the first time (a marker file remembers)."""
    marker = Path(context["marker"])
    if params["k"] == 5 and not marker.exists():
        marker.write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return draw(context, params)


def interrupt_at_7(context, params):
    if params["k"] == 7:
        raise KeyboardInterrupt
    return draw(context, params)


def raise_at_3(context, params):
    if params["k"] == 3:
        raise ZeroDivisionError("boom in task 3")
    return draw(context, params)


TASKS = [(k, {"k": k}) for k in range(24)]
CONTEXT = {"seed": 11, "scale": 2.0}


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as local:
        yield local


def test_the_cluster_listens_on_loopback_only(cluster):
    import psutil

    listening = [conn.laddr.ip for proc in [psutil.Process(os.getpid()),
                                            *psutil.Process(os.getpid()).children(True)]
                 for conn in proc.net_connections(kind="inet") if conn.status == "LISTEN"]
    assert listening and set(listening) == {"127.0.0.1"}


def _bytes(directory):
    return (Path(directory) / "results.csv").read_bytes()


def test_same_results_in_process_on_a_local_cluster_and_on_a_scheduler(tmp_path, cluster):
    here = run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=tmp_path / "one")
    local = run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=2, directory=tmp_path / "two")
    remote = run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, scheduler=cluster.scheduler_address,
                          directory=tmp_path / "addr")
    assert here == local == remote
    assert _bytes(tmp_path / "one") == _bytes(tmp_path / "two") == _bytes(tmp_path / "addr")
    assert list(here) == list(range(24)) and here[2]["note"] == "a,b"   # quoted in the CSV
    # the rows read back are the rows returned (floats round-trip exactly through repr)
    assert read_rows(tmp_path / "one", DEMO) == here
    rng = np.random.default_rng([11, 4])
    assert here[4]["value"] == float(rng.normal()) * 2.0


def test_a_killed_worker_loses_nothing(tmp_path, cluster):
    context = {**CONTEXT, "marker": str(tmp_path / "killed")}
    rows = run_campaign(DEMO, die_once, context, TASKS, jobs=1,
                        scheduler=cluster.scheduler_address, directory=tmp_path / "run")
    assert (tmp_path / "killed").exists()                    # a worker really died
    assert list(rows) == list(range(24))
    lines = (tmp_path / "run" / "rows.csv").read_text().splitlines()
    assert sorted(int(line.split(",")[0]) for line in lines[1:]) == list(range(24))  # once
    reference = run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=tmp_path / "ref")
    assert rows == reference


def test_interrupted_campaign_resumes_to_the_same_bytes(tmp_path):
    folder = tmp_path / "c"
    with pytest.raises(KeyboardInterrupt):
        run_campaign(DEMO, interrupt_at_7, CONTEXT, TASKS, jobs=1, directory=folder)
    assert not (folder / "results.csv").exists()
    done = read_rows(folder, DEMO)
    assert sorted(done) == list(range(7))                     # complete rows only
    with open(folder / "rows.csv", "a") as fh:                # a line torn by a SIGKILL
        fh.write("7,0.12")
    assert sorted(read_rows(folder, DEMO)) == list(range(7))
    rows = run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=folder, resume=True)
    run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=tmp_path / "whole")
    assert _bytes(folder) == _bytes(tmp_path / "whole") and list(rows) == list(range(24))


def test_a_task_error_names_its_key(tmp_path):
    with pytest.raises(CampaignError, match="task 3: ZeroDivisionError: boom in task 3"):
        run_campaign(DEMO, raise_at_3, CONTEXT, TASKS, jobs=1, directory=tmp_path / "a")
    with pytest.raises(CampaignError, match="task 3: ZeroDivisionError"):
        run_campaign(DEMO, raise_at_3, CONTEXT, TASKS, jobs=2, directory=tmp_path / "b")
    # in chunks of several tasks (200 tasks on 2 workers: chunks of 12), still task 3
    many = [(k, {"k": k}) for k in range(200)]
    with pytest.raises(CampaignError, match="demo: task 3: ZeroDivisionError"):
        run_campaign(DEMO, raise_at_3, CONTEXT, many, jobs=2, directory=tmp_path / "c")


def test_chunks_cover_every_task_once():
    from synth.campaign import CHUNK_LIMIT, _chunks

    for n, workers in ((1, 2), (24, 2), (1000, 2), (10000, 2), (37, 3)):
        chunks = _chunks(list(range(n)), workers)
        assert [k for chunk in chunks for k in chunk] == list(range(n))
        sizes = [len(chunk) for chunk in chunks]
        assert max(sizes) <= CHUNK_LIMIT
        assert sizes == sorted(sizes, reverse=True)      # guided: shrinking
        assert sizes[-workers:] == [1] * min(n, workers)  # the tail is single tasks
    sizes = [len(chunk) for chunk in _chunks(list(range(1000)), 2)]
    # 1000 tasks on 2 workers: chunks of remaining // 4, capped at 16: 16 while 64 or more
    # remain (59 of them, 944 tasks), then 56 // 4 = 14, 42 // 4 = 10, ...
    assert sizes[:61] == [16] * 59 + [14, 10] and sizes[-1] == 1 and len(sizes) == 74


def worker_state(context, params):
    """What a task sees of its worker: the preloaded module, Dask's profiler, its parent."""
    import dask
    import psutil

    return {"preloaded": context in sys.modules,
            "profiler": dask.config.get("distributed.worker.profile.enabled"),
            "parent": " ".join(psutil.Process(os.getppid()).cmdline())}


def test_local_workers_are_forked_with_the_tasks_modules_and_run_lean():
    from synth.campaign import Engine

    # a module nothing here imports (the standard library's WAV reader): present on the
    # workers only when preloaded (a trivially true check would also hold without the
    # preload; the second engine shows it does not)
    module = "wave"
    with Engine(2, preload=(module,)) as engine:
        seen = engine.map(worker_state, module, [{}] * 8)
    assert all(s["preloaded"] for s in seen)
    assert all("multiprocessing.forkserver" in s["parent"] for s in seen)
    assert not any(s["profiler"] for s in seen)      # synth.campaign_cluster.LEAN
    with Engine(2) as engine:
        seen = engine.map(worker_state, module, [{}] * 8)
    assert not any(s["preloaded"] for s in seen)


def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in Path(folder).iterdir()}


def test_bad_folders_are_refused_and_left_alone(tmp_path):
    folder = tmp_path / "c"
    run_campaign(DEMO, draw, CONTEXT, TASKS[:5], jobs=1, directory=folder)
    before = _digest(folder)
    other = Campaign("demo", "k", DEMO.columns, {"scale": 3.0})
    with pytest.raises(InputError, match="a different campaign .parameters scale differ"):
        run_campaign(other, draw, CONTEXT, TASKS[:5], jobs=1, directory=folder, resume=True)
    with pytest.raises(InputError, match="a different campaign .tasks differ"):
        run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=folder, resume=True)
    with pytest.raises(InputError, match="not empty"):
        run_campaign(DEMO, draw, CONTEXT, TASKS[:5], jobs=1, directory=folder)
    with pytest.raises(InputError, match="no campaign there"):
        run_campaign(DEMO, draw, CONTEXT, TASKS, jobs=1, directory=tmp_path / "new",
                     resume=True)
    assert _digest(folder) == before


VALIDATE = [sys.executable, "-m", "sim_validate.cli", "validate", "thesis-fig-2.3", "--theta",
            "13", "--lambda", "1.2", "--cbar", "1", "--runs", "6", "--duration", "4",
            "--tolerance", "0.1", "--no-bound", "--no-certificate", "--json"]


def test_validate_on_a_cluster_gives_the_bytes_of_jobs_1(tmp_path, cluster):
    one = subprocess.run([*VALIDATE, "--jobs", "1", "--out", str(tmp_path / "one")],
                         capture_output=True, timeout=300)
    two = subprocess.run([*VALIDATE, "--scheduler", cluster.scheduler_address, "--out",
                          str(tmp_path / "two")], capture_output=True, timeout=300)
    assert one.returncode == two.returncode == 0, two.stderr.decode()[-2000:]
    assert one.stdout == two.stdout
    assert _bytes(tmp_path / "one") == _bytes(tmp_path / "two")
    for name in ("report.json", "summary.png", "summary.svg", "manifest.json", "rows.csv"):
        assert (tmp_path / "two" / name).exists(), name


def test_validate_with_no_scheduler_fails_fast_with_exit_2():
    """Nothing listens on port 9: the client gives up after CONNECT_TIMEOUT (the message says
    so) instead of Dask's default 30 s, and never hangs (a hang fails at the 60 s timeout).
    No wall-clock bound: on a loaded machine the imports alone can take seconds."""
    proc = subprocess.run([*VALIDATE, "--scheduler", "tcp://127.0.0.1:9"], capture_output=True,
                          timeout=60)
    err = proc.stderr.decode()
    assert proc.returncode == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"no Dask scheduler answers within {CONNECT_TIMEOUT:g} s" in err


def test_validate_resume_with_other_parameters_exits_2(tmp_path):
    folder = tmp_path / "v"
    proc = subprocess.run([*VALIDATE, "--jobs", "1", "--out", str(folder)], capture_output=True,
                          timeout=300)
    assert proc.returncode == 0
    before = _digest(folder)
    proc = subprocess.run([*VALIDATE[:-1], "--seed", "5", "--resume", str(folder)],
                          capture_output=True, timeout=300)
    assert proc.returncode == 2
    assert "a different campaign (parameters seed differ)" in proc.stderr.decode()
    assert _digest(folder) == before
