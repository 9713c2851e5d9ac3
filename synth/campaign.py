"""Campaigns: many independent seeded tasks, streamed to disk, in one process or on Dask.

A *campaign* evaluates ``function(context, params)`` for a list of tasks, each with an integer
key and a dict of parameters, and collects one row (a flat dict) per task.  It is the layer
under ``sim-validate validate`` (one task per seeded run), ``synth sweep`` (one task per grid
point) and ``synth tune``'s candidate evaluation.

Engines
    ``jobs=1`` without a scheduler runs the tasks in this process, in key order, and starts no
    cluster.  Otherwise the tasks go to a ``dask.distributed`` cluster: a ``LocalCluster`` of
    ``jobs`` single-threaded worker processes on the loopback interface, started and stopped by
    the campaign, or an existing cluster at ``scheduler`` (or the environment variable
    ``DASK_SCHEDULER_ADDRESS``), which is left running.  The local cluster lives in a host
    process of its own session (:mod:`synth.campaign_cluster`): a Ctrl-C reaches the campaign,
    not the workers.  The context is sent to the workers once (scattered); a task that raises
    fails the campaign with its key (the runs are deterministic: no retry), and a worker that
    dies has its tasks rescheduled by the scheduler on the others (up to
    :data:`synth.campaign_cluster.RETRIES` times each).

Nothing lost
    Each row is appended to ``DIR/rows.csv`` as one line, flushed, when its task finishes; the
    campaign's parameters are in ``DIR/manifest.json`` (written atomically before the first
    task).  ``resume=True`` reads the rows already there (a torn last line, left by a killed
    process, is dropped) and runs only the missing keys; a folder whose manifest holds other
    parameters is refused (:class:`~synth.exceptions.InputError`) and nothing is overwritten.
    When every task is done, ``DIR/results.csv`` holds the rows sorted by key, written
    atomically: the same seeds give byte-identical files whatever the engine or the number of
    workers (rows are rendered with ``repr`` of each float, which round-trips exactly).

Progress
    A :class:`synth.progress.Progress` (or None) advances per finished task and shows the
    running and failed counts; the bar shows the rate and the time left.
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from .exceptions import InputError, SynthError
from .fileio import atomic_write_text, dumps_json

if TYPE_CHECKING:
    from distributed import Client

    from .progress import Progress

__all__ = ["Column", "Campaign", "Engine", "run_campaign", "read_rows", "prepare_folder",
           "one_blas_thread",
           "probe_scheduler",
           "SCHEDULER_ENV", "CONNECT_TIMEOUT", "HOST_GRACE", "CampaignError"]

#: The environment variable naming a Dask scheduler to connect to (Dask's own convention).
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: Seconds to wait for a scheduler given by address before refusing it (exit status 2).
CONNECT_TIMEOUT = 5.0
#: Seconds the cluster host gets to close its cluster before it is killed.
HOST_GRACE = 15.0

_KINDS = ("int", "float", "bool", "str")

#: One row of a campaign's table (column name -> value), one task's parameters, a task.
Row = dict[str, Any]
Params = dict[str, Any]
Task = tuple[int, Params]
#: A task's function: ``function(context, params) -> row``.
TaskFunction = Callable[[Any, Params], Row]


class CampaignError(SynthError, RuntimeError):
    """A task raised, or a task was lost beyond its retries (exit status 3, a failed run)."""

    exit_code = 3


@dataclass(frozen=True)
class Column:
    """One column of a campaign's table: its name and kind ("int", "float", "bool", "str").

    Every kind accepts None (written as an empty field); a float that is not finite is
    written as None too, so no result file holds NaN or infinity.
    """

    name: str
    kind: str = "float"

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(f"column {self.name}: unknown kind {self.kind!r}")

    def render(self, value: Any) -> str:
        """The field of ``value`` in ``rows.csv`` (``repr`` of a float; empty for None)."""
        if value is None:
            return ""
        if self.kind == "float":
            value = float(value)
            return repr(value) if math.isfinite(value) else ""
        if self.kind == "int":
            return str(int(value))
        if self.kind == "bool":
            return "true" if value else "false"
        return str(value)

    def parse(self, text: str) -> int | float | bool | str | None:
        """The value of a field of ``rows.csv`` (the inverse of :meth:`render`)."""
        if text == "":
            return None
        if self.kind == "float":
            return float(text)
        if self.kind == "int":
            return int(text)
        if self.kind == "bool":
            if text not in ("true", "false"):
                raise InputError(f"column {self.name}: {text!r} is not true or false")
            return text == "true"
        return text


@dataclass
class Campaign:
    """What a campaign computes: its name, table columns and identifying parameters.

    Attributes
    ----------
    name : str
        E.g. "sim-validate validate", "synth sweep".
    key : str
        The column holding each task's key (an int column).
    columns : sequence of Column
    parameters : dict
        JSON-serialisable description of everything the rows depend on; a resume folder must
        hold the same.
    passed : str, optional
        A bool column whose false value marks a failed task (a run that did not converge, a
        point not certified), counted on the progress line.
    """

    name: str
    key: str
    columns: Sequence[Column]
    parameters: dict[str, Any]
    passed: str = ""

    def __post_init__(self) -> None:
        self.columns = tuple(self.columns)
        names = [c.name for c in self.columns]
        if self.key not in names:
            raise InputError(f"{self.name}: the key column {self.key!r} is not a column")
        if len(set(names)) != len(names):
            raise InputError(f"{self.name}: duplicate column names")

    def manifest(self, tasks: int) -> dict[str, Any]:
        """The folder's ``manifest.json`` for ``tasks`` tasks."""
        return {"campaign": self.name, "key": self.key,
                "columns": [[c.name, c.kind] for c in self.columns],
                "parameters": self.parameters, "tasks": tasks}

    def line(self, row: Mapping[str, Any]) -> str:
        """One line of ``rows.csv`` (with its newline)."""
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerow(
            [c.render(row.get(c.name)) for c in self.columns])
        return buffer.getvalue()

    def header(self) -> str:
        """The header line of ``rows.csv`` (with its newline)."""
        return ",".join(c.name for c in self.columns) + "\n"


def read_rows(directory: str | PathLike[str], campaign: Campaign) -> dict[Any, Row]:
    """The complete rows of ``directory/rows.csv`` (``{key: row}``), dropping a torn last line.
    """
    path = Path(directory) / "rows.csv"
    if not path.exists():
        return {}
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):   # a line cut by a killed process
        text = text[:text.rfind("\n") + 1]
    lines = text.splitlines()
    if not lines:
        return {}
    if lines[0] + "\n" != campaign.header():
        raise InputError(f"{path}: its columns are not this campaign's "
                         f"({lines[0][:60]!r})")
    rows: dict[Any, Row] = {}
    for number, fields in enumerate(csv.reader(lines[1:]), start=2):
        if len(fields) != len(campaign.columns):
            raise InputError(f"{path}:{number}: {len(fields)} fields, expected "
                             f"{len(campaign.columns)}")
        try:
            row = {c.name: c.parse(f) for c, f in zip(campaign.columns, fields)}
        except ValueError as exc:
            raise InputError(f"{path}:{number}: {exc}") from None
        rows[row[campaign.key]] = row
    return rows


def _difference(found: Mapping[str, Any], wanted: Mapping[str, Any]) -> str | None:
    """The first field in which two manifests differ (for ``parameters``: which keys), or
    None."""
    for field in ("campaign", "key", "columns", "parameters", "tasks"):
        if found.get(field) != wanted[field]:
            if field == "parameters" and isinstance(found.get(field), dict):
                differ = sorted(k for k in set(found[field]) | set(wanted[field])
                                if found[field].get(k) != wanted[field].get(k))
                return "parameters " + ", ".join(differ)
            return field
    return None


def prepare_folder(directory: str | PathLike[str], campaign: Campaign, n_tasks: int,
                   resume: bool, what: str = "campaign") -> dict[Any, Row]:
    """Create a campaign's folder with its manifest, or check the one to resume.

    Returns the rows already done (``{key: row}``; empty for a new folder).  Refused with an
    :class:`~synth.exceptions.InputError`, and nothing changed: a new folder that is not
    empty, a resume folder without a manifest (``what`` names it in the message) or with
    another campaign's.
    """
    import json

    directory = Path(directory)
    manifest_path = directory / "manifest.json"
    wanted = campaign.manifest(n_tasks)
    if resume:
        if not manifest_path.is_file():
            raise InputError(f"--resume {directory}: no {what} there (no manifest.json)")
        try:
            found = json.loads(manifest_path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise InputError(f"{manifest_path}: unreadable ({exc})") from None
        differ = _difference(found if isinstance(found, dict) else {}, wanted)
        if differ is not None:
            raise InputError(f"--resume {directory}: a different campaign ({differ} differ); "
                             "nothing was changed")
        return read_rows(directory, campaign)
    if directory.exists() and not directory.is_dir():
        raise InputError(f"{directory}: not a folder")
    if directory.exists() and any(directory.iterdir()):
        raise InputError(f"{directory}: not empty; give an empty or new folder, or --resume it")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        atomic_write_text(manifest_path, dumps_json(wanted) + "\n")
    except OSError as exc:
        raise InputError(f"{directory}: cannot write ({exc.strerror or exc})") from None
    return {}


def _call_chunk(name: str, function: TaskFunction, context: Any,
                chunk: Sequence[Task]) -> list[tuple[int, Row]]:
    """Run a chunk of ``(key, params)`` tasks on a worker: ``[(key, row), ...]``; a task that
    raises fails the chunk with a :class:`CampaignError` naming its key (see
    :func:`_guarded`)."""
    with one_blas_thread():
        return [(key, _guarded(name, key, function, context, params)) for key, params in chunk]


def one_blas_thread() -> AbstractContextManager[Any]:
    """Every task runs with one BLAS/OpenMP thread, in this process and on any worker.

    A matrix product split over several threads can round differently from a single-threaded
    one, so results would depend on where a task ran (Dask's local workers get one thread from
    their environment; this process and the workers of a user's cluster may have many).  One
    thread everywhere makes a seeded campaign's rows the same bytes whatever the engine, on any
    machine; the tasks are parallel across workers instead.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


#: Tasks per Dask task at most.  A run of the default example takes ~30 ms and each Dask
#: task costs a few ms of CPU in this process, the scheduler and the worker, so single runs
#: would lose ~10-20 %; on 1000 runs on 2 workers, chunks of at most 16 were 2 % faster than
#: chunks of at most 8 (``benchmarks/bench_campaign.py``), and a chunk lost with its worker
#: costs ~0.5 s.
CHUNK_LIMIT = 16
#: The remaining tasks are split into chunks of ``remaining // (CHUNK_SHARE * workers)``.
CHUNK_SHARE = 2


def _chunks(tasks: Sequence[Task], workers: int) -> list[Sequence[Task]]:
    """Consecutive chunks of ``tasks``, each of ``remaining // (CHUNK_SHARE * workers)`` tasks,
    between 1 and :data:`CHUNK_LIMIT` (guided self-scheduling, Polychronopoulos & Kuck 1987).

    The chunks shrink towards the end, where the last ones hold single tasks: Dask hands
    them out in order, so a worker that finishes early idles for one task at most, not for a
    whole chunk (~0.5 s for the default example's chunks of 16).
    """
    chunks: list[Sequence[Task]] = []
    start, share = 0, max(1, CHUNK_SHARE * workers)
    while start < len(tasks):
        size = max(1, min(CHUNK_LIMIT, (len(tasks) - start) // share))
        chunks.append(tasks[start:start + size])
        start += size
    return chunks


def _connect(address: str) -> Client:
    """A client of the scheduler at ``address``, or InputError within CONNECT_TIMEOUT."""
    from distributed import Client

    try:
        return Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InputError(f"--scheduler {address}: no Dask scheduler answers within "
                         f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__})") from None
    except ValueError as exc:   # a malformed address
        raise InputError(f"--scheduler {address}: {exc}") from None


def probe_scheduler(scheduler: str | None = None) -> None:
    """Refuse, before any work, a scheduler (given or ``$DASK_SCHEDULER_ADDRESS``) that does
    not answer within :data:`CONNECT_TIMEOUT` (:class:`~synth.exceptions.InputError`)."""
    address = scheduler or os.environ.get(SCHEDULER_ENV)
    if address:
        _connect(address).close()


class _DaskEngine:
    """The Dask client of a campaign: on a local cluster it owns, or on a given scheduler.

    The local cluster runs in a host process (:mod:`synth.campaign_cluster`) started in a
    session of its own, so that the SIGINT of a Ctrl-C at a terminal reaches this process and
    not the workers; :meth:`close` closes the host's standard input, and the host closes the
    cluster and exits (it is killed after :data:`HOST_GRACE` seconds otherwise).
    """

    def __init__(self, jobs: int, scheduler: str | None, preload: Sequence[str] = ()) -> None:
        self.host: Any = None   # the host's subprocess.Popen
        self._client: Client | None = None
        if scheduler:
            self._client = _connect(scheduler)
            return
        import subprocess
        import tempfile

        from .campaign_cluster import die_with_parent

        # the host starts now and is connected to at first use, so that its start-up (about
        # 1 s) overlaps whatever the caller does meanwhile
        self._log = tempfile.TemporaryFile()
        self.host = subprocess.Popen(
            [sys.executable, "-m", "synth.campaign_cluster", str(jobs), *preload],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._log,
            start_new_session=True, preexec_fn=die_with_parent)

    @property
    def client(self) -> Client:
        """The Dask client (connecting to the local cluster's host when first asked)."""
        if self._client is None:
            try:
                address = self.host.stdout.readline().decode().strip()
                if not address:
                    self.host.wait(HOST_GRACE)
                    self._log.seek(0)
                    last = (self._log.read().decode(errors="replace").strip().splitlines()
                            or ["no message"])[-1]
                    raise CampaignError(f"the local Dask cluster did not start: {last}")
                from distributed import Client

                self._client = Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
            except BaseException:
                self.close()
                raise
        return self._client

    def run(self, name: str, function: TaskFunction, context: Any,
            tasks: Iterable[Task]) -> Iterator[tuple[int, Row]]:
        """Submit the tasks and yield ``(key, row)`` as they complete (see :class:`Engine`).
        """
        from distributed import as_completed
        from distributed.client import FutureCancelledError

        client = self.client
        [shared] = client.scatter([context], broadcast=True, hash=False)   # one future
        token = f"{name.replace(' ', '-')}-{time.time_ns()}"
        workers = sum(client.nthreads().values()) or 1
        futures = []
        try:
            for chunk in _chunks(list(tasks), workers):
                # no retries of a task that raises (the runs are deterministic); a chunk lost
                # with its worker is rescheduled by the scheduler, up to its allowed-failures
                fut = client.submit(_call_chunk, name, function, shared, chunk,
                                    key=f"{token}-{chunk[0][0]}", pure=False)
                futures.append(fut)
            for fut in as_completed(futures, loop=client.loop):
                try:
                    rows = fut.result()
                except (SynthError, FutureCancelledError):
                    raise
                except Exception as exc:   # lost beyond its retries (KilledWorker), say
                    raise CampaignError(f"{name}: {type(exc).__name__}: {exc}") from exc
                yield from rows
        finally:
            for fut in futures:
                fut.release()
            shared.release()

    def close(self) -> None:
        try:
            if self._client is not None:
                self._client.close()
                self._client = None
        finally:
            if self.host is not None:
                try:
                    self.host.stdin.close()
                    self.host.wait(HOST_GRACE)
                except Exception:   # stuck, or interrupted again: no process is left behind
                    self.host.kill()
                    self.host.wait()
                self._log.close()


def run_campaign(campaign: Campaign, function: TaskFunction, context: Any,
                 tasks: Sequence[Task], *, jobs: int = 1, scheduler: str | None = None,
                 directory: str | PathLike[str] | None = None, resume: bool = False,
                 progress: Progress | None = None,
                 engine: Engine | None = None) -> dict[Any, Row]:
    """Run the tasks and return ``{key: row}`` for all of them.

    Parameters
    ----------
    campaign : Campaign
    function : callable
        ``function(context, params) -> dict`` (a module-level function: it is pickled).
    context : object
        Shared by every task (sent once to each worker).
    tasks : sequence of (int, dict)
        ``(key, params)``; keys unique.
    jobs : int
        Local worker processes; 1 runs in this process (unless ``scheduler`` is given).
    scheduler : str, optional
        Address of an existing Dask scheduler (default: ``$DASK_SCHEDULER_ADDRESS``, if set).
    directory : path, optional
        Where the rows stream (``rows.csv``, ``manifest.json``, then ``results.csv``).
    resume : bool
        Continue the campaign in ``directory``.
    progress : synth.progress.Progress or None
    engine : Engine, optional
        An open engine to run on (then ``jobs`` and ``scheduler`` are not used, and the
        engine is left open).

    Raises
    ------
    InputError
        A directory that is not empty (without ``resume``), a resume folder of a different
        campaign, a scheduler that does not answer.
    CampaignError
        A task raised (the first error, with its key), or was lost beyond its retries.
    """
    done = _rows_done(campaign, tasks, directory, resume)
    todo = [(k, p) for k, p in tasks if k not in done]
    if progress:
        progress.update(len(done))
    rows = dict(done)
    stream = None if directory is None else _open_rows(Path(directory) / "rows.csv", campaign)
    own = engine is None and bool(todo)
    try:
        if todo:
            if engine is None:   # own
                engine = Engine(jobs, scheduler, preload=(function.__module__,))
            results = engine.run(campaign.name, function, context, todo)
            for finished, (key, row) in enumerate(results, start=1):
                _record(campaign, key, row, rows, stream)
                if progress:
                    progress.update(1, status=_status(campaign, rows, len(todo) - finished))
    finally:
        if stream is not None:
            stream.close()
        if own and engine is not None:   # None: Engine() itself raised
            engine.close()
    if directory is not None:
        table = campaign.header() + "".join(campaign.line(rows[k]) for k in sorted(rows))
        atomic_write_text(Path(directory) / "results.csv", table)
    return {k: rows[k] for k in sorted(rows)}


def _rows_done(campaign: Campaign, tasks: Sequence[Task],
               directory: str | PathLike[str] | None, resume: bool) -> dict[Any, Row]:
    """The rows already on disk (``{key: row}``, none without ``directory``), after checking
    the task keys and the folder (:func:`prepare_folder`)."""
    keys = [k for k, _ in tasks]
    if len(set(keys)) != len(keys):
        raise InputError(f"{campaign.name}: duplicate task keys")
    done = (prepare_folder(directory, campaign, len(tasks), resume) if directory is not None
            else {})
    stray = set(done) - set(keys)
    if stray:
        raise InputError(f"--resume {directory}: rows for keys this campaign does not have "
                         f"({sorted(stray)[:3]})")
    return done


def _open_rows(path: Path, campaign: Campaign) -> IO[str]:
    """``rows.csv`` opened for appending: with its header when new, without a torn last line
    when resumed."""
    fresh = not path.exists() or path.stat().st_size == 0
    if not fresh:
        _truncate_torn_line(path)
    stream = open(path, "a", encoding="utf-8", newline="")
    if fresh:
        stream.write(campaign.header())
        stream.flush()
    return stream


def _truncate_torn_line(path: Path) -> None:
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


def _record(campaign: Campaign, key: int, row: Mapping[str, Any], rows: dict[Any, Row],
            stream: IO[str] | None) -> None:
    row = dict(row)
    row[campaign.key] = key
    rows[key] = {c.name: c.parse(c.render(row.get(c.name))) for c in campaign.columns}
    if stream is not None:
        stream.write(campaign.line(row))   # one line per row, then flushed: complete rows only
        stream.flush()


def _status(campaign: Campaign, rows: Mapping[Any, Row], pending: int) -> str:
    """The progress line's text: tasks pending and rows that failed (``campaign.passed``)."""
    text = f"{pending} pending"
    if campaign.passed:
        text += f", {sum(r[campaign.passed] is False for r in rows.values())} failed"
    return text


class Engine:
    """Where a campaign's tasks run: this process, a local Dask cluster, or a scheduler.

    ``Engine(1)`` runs tasks here in order and starts nothing; ``Engine(jobs)`` with
    ``jobs > 1`` starts a local cluster (see :class:`_DaskEngine`), and ``scheduler`` (or
    ``$DASK_SCHEDULER_ADDRESS``) connects to an existing one.  One engine serves several
    batches (``synth tune`` evaluates its candidates step by step on one cluster); use it as
    a context manager so that what it started is stopped.

    ``preload`` names the modules of the tasks' functions: a local cluster's workers start
    with them imported (they are forked from a server that imported them while the cluster
    started, :mod:`synth.campaign_cluster`), so that the first tasks do not wait for the
    imports.  A given scheduler's workers import them at their first task, as usual.
    """

    def __init__(self, jobs: int = 1, scheduler: str | None = None,
                 preload: Sequence[str] = ()) -> None:
        scheduler = scheduler or os.environ.get(SCHEDULER_ENV) or None
        self.dask: _DaskEngine | None = (None if (jobs == 1 and not scheduler)
                     else _DaskEngine(jobs, scheduler, tuple(preload)))

    def __enter__(self) -> Engine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop what the engine started (a local cluster); a given scheduler keeps running."""
        if self.dask is not None:
            self.dask.close()
            self.dask = None

    def run(self, name: str, function: TaskFunction, context: Any,
            tasks: Iterable[Task]) -> Iterator[tuple[int, Row]]:
        """Yield ``(key, row)`` for ``tasks`` (``(key, params)`` pairs) as they finish (in
        key order in this process).  A task that raises stops the batch with a
        :class:`CampaignError` naming its key (a :class:`~synth.exceptions.SynthError` passes
        through as it is)."""
        if self.dask is None:
            with one_blas_thread():
                for key, params in tasks:
                    yield key, _guarded(name, key, function, context, params)
            return
        yield from self.dask.run(name, function, context, tasks)

    def map(self, function: TaskFunction, context: Any, params: Sequence[Params],
            name: str = "tasks") -> list[Row]:
        """``[function(context, p) for p in params]``, evaluated on the engine."""
        rows = dict(self.run(name, function, context, list(enumerate(params))))
        return [rows[k] for k in range(len(params))]


def _guarded(name: str, key: int, function: TaskFunction, context: Any,
             params: Params) -> Row:
    try:
        return function(context, params)
    except SynthError:
        raise
    except Exception as exc:
        raise CampaignError(f"{name}: task {key}: {type(exc).__name__}: {exc}") from exc
