"""Batch planning: many scene files planned on every core, or on a Dask cluster.

``plan_many(scenes, out_dir)`` (and ``ipoa batch SCENES... -o OUT_DIR``) plans every scene and
writes, per scene, ``OUT_DIR/<name>.json``: the result file of ``ipoa plan`` byte for byte
(``docs/scene-format.md``, written by :func:`ipoa.scene.write_result`), then
``OUT_DIR/summary.json`` (one row per scene: solved, times, lengths) and, when matplotlib is
installed, ``OUT_DIR/plan_times.png``, a histogram of the plan times.

Scenes are given as files, folders or JSON-lines files:

- a ``.json`` file is one scene, named after the file's stem;
- a folder stands for its ``*.json`` and ``*.jsonl`` files (not its sub-folders), sorted;
- a ``.jsonl`` file holds one scene object a line (blank lines are skipped). A line's scene
  is named by its ``"id"`` (or ``"name"``) key when it has one, a string of letters, digits,
  ``.``, ``_`` and ``-``; that key is not a scene key and is removed before the scene is read.
  Otherwise it is named ``<the file's stem>-<line number>``, lines counted from 1. Relative
  robot paths are relative to the JSON-lines file's folder.

Two scenes with the same name are refused before anything is planned, as is a scene named
``summary``.

Executors: by default a local process pool (``concurrent.futures.ProcessPoolExecutor``,
``forkserver`` context where the platform has it, else ``spawn``) of ``workers`` processes,
each of which imports ipoa once and plans many scenes (the built-in arms are cached per
process). With ``client`` (a ``dask.distributed.Client``) or ``scheduler`` (its address,
``tcp://host:8786``) the scenes run on a Dask cluster instead; Dask is imported only then
(``pip install "ipoa[distributed]"``).

Determinism: every scene is planned from its own seed, in a process of its own choosing, so
the results are the same bit for bit whatever the executor and the number of workers, and
the same as ``ipoa plan`` gives (minus the wall times, ``metrics.plan_time_s``), provided no
scene sets a ``time_limit`` (a wall-clock budget stops the search at a time that depends on
the machine's load).

Faults:

- an invalid scene gets a result file with ``"success": false``, its one-line error as the
  ``message`` and an ``"error"`` entry (``{"kind": "invalid", "type": ..., "field": ...}``),
  and the batch goes on; a scene whose planning raised an unexpected exception gets the same
  with ``"kind": "internal"``;
- a scene past its ``time_limit`` is returned by the planner as unsolved (the planner stops
  its search at the deadline and reports "time limit reached");
- a worker process killed mid-batch loses no result: the local pool is restarted for the
  scenes not yet finished (a scene that was being planned in a process that died is tried
  again, up to ``max_attempts`` times, then recorded with an internal error); Dask
  resubmits on its own (up to its ``distributed.scheduler.allowed-failures``);
- run again with the same ``out_dir``, a batch skips every scene that already has a finished
  result (a result file of a plan, solved or not; error results are planned again). Every
  file is written to a temporary file in ``out_dir`` and moved into place with
  :func:`os.replace`, so no result file is ever half written.
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing
import os
import re
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InvalidInputError, IpoaError, SceneFormatError
from .io.scene import load_scene, scene_from_data, write_result
from .planning.fitness import prepare_kernels
from .planning.result import RESULT_FORMAT
from .validation import check_integer, check_positive, parse_json

__all__ = [
    "SceneJob",
    "BatchRow",
    "BatchReport",
    "collect_scenes",
    "plan_many",
    "plan_job",
    "run_tasks",
    "pool_map",
    "default_workers",
    "is_finished_result",
    "write_atomic",
    "format_report",
    "TaskDied",
    "STATUSES",
    "SUMMARY_FILE",
    "HISTOGRAM_FILE",
]

STATUSES = ("solved", "unsolved", "invalid", "internal")
"""A scene's outcome: a certified plan, a plan without one, an invalid scene, an internal error."""
SUMMARY_FILE = "summary.json"
"""Name of the batch summary in the output folder."""
HISTOGRAM_FILE = "plan_times.png"
"""Name of the histogram of plan times in the output folder (when matplotlib is installed)."""
_NAME = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9._-]*$")
_RESERVED = ("summary",)


@dataclass(frozen=True)
class SceneJob:
    """One scene to plan, small enough to send to a worker.

    Attributes:
        name: The scene's name: its result is ``<name>.json``.
        source: Where it comes from: a file path, or ``path:line`` in a JSON-lines file.
        path: The scene file to read, or None when ``data`` holds the scene.
        data: The parsed scene object of a JSON-lines line (None for a scene file).
        base_dir: Folder that relative robot paths are relative to.
        error: A one-line error found while collecting it (a malformed line), or None.
    """

    name: str
    source: str
    path: str | None = None
    data: Mapping[str, Any] | None = None
    base_dir: str | None = None
    error: str | None = None


@dataclass(frozen=True)
class BatchRow:
    """What happened to one scene of a batch.

    Attributes:
        name: The scene's name.
        source: Where it came from (see :class:`SceneJob`).
        status: One of :data:`STATUSES`.
        message: The result's message (the error for an invalid scene).
        plan_time_s: Wall time of the planning call [s] (None for an error).
        cpu_time_s: CPU time of the planning call in its worker [s] (None for an error or
            a resumed scene): well below ``plan_time_s`` when the machine is oversubscribed.
        ee_path_length: End-effector path length [m] (None for an error).
        joint_variation: Sum of |dq| over the motion [rad] (None for an error).
        intermediate_points: Number of intermediate points of the plan (None for an error).
        resumed: The result was already in the output folder and was not planned again.
        attempts: Times the scene was started (more than 1 after a worker died).
    """

    name: str
    source: str
    status: str
    message: str
    plan_time_s: float | None = None
    cpu_time_s: float | None = None
    ee_path_length: float | None = None
    joint_variation: float | None = None
    intermediate_points: int | None = None
    resumed: bool = False
    attempts: int = 1

    def to_data(self) -> dict[str, Any]:
        """JSON-ready form (a row of ``summary.json``)."""
        return {
            "name": self.name,
            "source": self.source,
            "status": self.status,
            "solved": self.status == "solved",
            "message": self.message,
            "plan_time_s": self.plan_time_s,
            "cpu_time_s": self.cpu_time_s,
            "ee_path_length": self.ee_path_length,
            "joint_variation": self.joint_variation,
            "intermediate_points": self.intermediate_points,
            "resumed": self.resumed,
            "attempts": self.attempts,
        }


@dataclass(frozen=True)
class BatchReport:
    """The outcome of :func:`plan_many`.

    Attributes:
        rows: One row per scene, in the order the scenes were given.
        wall_time_s: Wall time of the whole batch [s], start-up of the workers included.
        executor: ``"local"`` or ``"dask"``.
        workers: Local worker processes (None for Dask).
        results: The result objects by scene name when no ``out_dir`` was given (else empty).
    """

    rows: tuple[BatchRow, ...]
    wall_time_s: float
    executor: str
    workers: int | None
    results: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def count(self, status: str) -> int:
        """Number of scenes with ``status`` (one of :data:`STATUSES`)."""
        return sum(r.status == status for r in self.rows)

    @property
    def exit_code(self) -> int:
        """The CLI's exit code: 1 some internal error, else 2 some scene invalid, else 3 some
        scene unsolved, else 0 (the codes of ``ipoa plan``).
        """
        if self.count("internal"):
            return 1
        if self.count("invalid"):
            return 2
        if self.count("unsolved"):
            return 3
        return 0

    def to_data(self) -> dict[str, Any]:
        """``summary.json``: totals, then the table of scenes."""
        planned = [r for r in self.rows if not r.resumed]
        times = sorted(r.plan_time_s for r in self.rows if r.plan_time_s is not None)
        return {
            "scenes": len(self.rows),
            **{status: self.count(status) for status in STATUSES},
            "resumed": len(self.rows) - len(planned),
            "executor": self.executor,
            "workers": self.workers,
            "wall_time_s": self.wall_time_s,
            "scenes_per_s": len(planned) / self.wall_time_s if planned and self.wall_time_s > 0 else None,
            "median_plan_time_s": _median(times),
            "total_plan_time_s": sum(times) if times else None,
            "total_cpu_time_s": sum(r.cpu_time_s for r in planned if r.cpu_time_s is not None) if planned else None,
            "table": [r.to_data() for r in self.rows],
        }


def _median(values: Sequence[float]) -> float | None:
    if not values:
        return None
    n = len(values)
    return float(values[n // 2]) if n % 2 else float((values[n // 2 - 1] + values[n // 2]) / 2)


def default_workers() -> int:
    """The cores this process may use (its CPU affinity where the platform tells)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:  # pragma: no cover - macOS, Windows
        return os.cpu_count() or 1


# --------------------------------------------------------------------------------------
# collecting the scenes
# --------------------------------------------------------------------------------------


def collect_scenes(inputs: Iterable[str | os.PathLike[str]]) -> list[SceneJob]:
    """The scenes of files, folders and JSON-lines files (see the module docstring).

    Raises:
        InvalidInputError: A path that does not exist, a folder with no scene file, or two
            scenes with the same name (field ``scenes``).
    """
    jobs: list[SceneJob] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.is_file() and p.suffix in (".json", ".jsonl"))
            if not files:
                raise InvalidInputError("scenes", str(path), "the folder has no .json or .jsonl scene file")
        elif path.is_file():
            files = [path]
        else:
            raise InvalidInputError("scenes", str(path), "no such file or folder")
        for f in files:
            jobs.extend(_jsonl_jobs(f) if f.suffix == ".jsonl" else [SceneJob(f.stem, str(f), path=str(f), base_dir=str(f.parent))])
    seen: dict[str, str] = {}
    for job in jobs:
        if job.name in _RESERVED:
            raise InvalidInputError("scenes", job.source, f"a scene may not be named {job.name!r} (the batch's own {job.name}.json)")
        if not _NAME.match(job.name):
            raise InvalidInputError("scenes", job.source, f"{job.name!r} cannot name a result file (letters, digits, '.', '_' and '-')")
        if job.name in seen:
            raise InvalidInputError(
                "scenes", job.source, f"its name {job.name!r} is also the name of {seen[job.name]} (results would overwrite each other)"
            )
        seen[job.name] = job.source
    return jobs


def _jsonl_jobs(path: Path) -> list[SceneJob]:
    """One job per non-blank line of a JSON-lines file."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidInputError("scenes", str(path), f"cannot read the file: {err}") from None
    jobs = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        name, source = f"{path.stem}-{number}", f"{path}:{number}"
        try:
            data = parse_json(line, "scene", source, line=number)
        except SceneFormatError as err:
            jobs.append(SceneJob(name, source, error=str(err)))
            continue
        if isinstance(data, dict):
            keys = [k for k in ("id", "name") if k in data]
            if len(keys) == 2:
                jobs.append(SceneJob(name, source, error=f"scene: give either id or name, not both (got {source!r})"))
                continue
            if keys:
                given = data.pop(keys[0])
                if not isinstance(given, str) or not _NAME.match(given):
                    jobs.append(SceneJob(name, source, error=f"{keys[0]}: must be a string of letters, digits, '.', '_' and '-' (got {given!r})"))
                    continue
                name = given
        jobs.append(SceneJob(name, source, data=data, base_dir=str(path.parent)))
    return jobs


# --------------------------------------------------------------------------------------
# planning one scene (runs in a worker)
# --------------------------------------------------------------------------------------


def _error_result(kind: str, err: BaseException | str) -> dict[str, Any]:
    """The result object of a scene that could not be planned: format 1's ``success`` and
    ``message`` and an ``error`` entry (``kind`` ``"invalid"`` or ``"internal"``).
    """
    if isinstance(err, str):
        message, entry = err, {"kind": kind, "type": "SceneFormatError" if kind == "invalid" else "WorkerError"}
    else:
        message = str(err) if kind == "invalid" else f"internal error: {type(err).__name__}: {err}"
        entry = {"kind": kind, "type": type(err).__name__}
        if isinstance(err, InvalidInputError):
            entry["field"] = err.field
    message = " ".join(message.split())  # one line
    return {"format": RESULT_FORMAT, "success": False, "message": message, "error": entry}


def plan_job(job: SceneJob, dt: float = 0.01, time_limit: float | None = None) -> tuple[str, str, dict[str, Any]]:
    """Read and plan one scene; never raises for the scene's sake.

    Args:
        job: The scene.
        dt: Time step of the written trajectory [s].
        time_limit: Planning budget [s] for a scene that sets no ``time_limit`` of its own
            (None: none).

    Returns:
        ``(status, text, summary)``: one of :data:`STATUSES`; the result file's text (for a
        plan, exactly what ``ipoa plan -o`` writes); the row's numbers.
    """
    if job.error is not None:
        return "invalid", _dump(_error_result("invalid", job.error)), {}
    try:
        if job.path is not None:
            scene = load_scene(job.path)
        else:
            scene = scene_from_data(job.data, base_dir=job.base_dir, source=job.source)
        if time_limit is not None and scene.time_limit is None:
            scene = dataclasses.replace(scene, settings=dataclasses.replace(scene.settings, time_limit=float(time_limit)))
        cpu_started = time.process_time()
        plan = scene.plan()
        cpu_time = time.process_time() - cpu_started
        text = write_result(plan, None, dt=dt) + "\n"
    except IpoaError as err:
        return "invalid", _dump(_error_result("invalid", err)), {}
    except Exception as err:  # noqa: BLE001 - one scene's bug must not end the batch
        return "internal", _dump(_error_result("internal", err)), {}
    m = plan.metrics
    summary = {
        "plan_time_s": m.plan_time_s,
        "ee_path_length": m.ee_path_length,
        "joint_variation": m.joint_variation,
        "intermediate_points": len(plan.intermediate_points),
        "cpu_time_s": cpu_time,
        "message": plan.message,
    }
    return ("solved" if plan.success else "unsolved"), text, summary


def _dump(result: Mapping[str, Any]) -> str:
    return json.dumps(result, allow_nan=False) + "\n"


# --------------------------------------------------------------------------------------
# the pool: local processes or Dask
# --------------------------------------------------------------------------------------


_STARTED: Any = None  # in a local worker: the queue on which it says which task it starts


def _worker_init(started: Any) -> None:
    """Local worker start-up (importing this module imported the planner): keep the start queue."""
    global _STARTED
    _STARTED = started


def _run_task(fn: Callable[..., Any], index: int, args: tuple[Any, ...]) -> Any:
    if _STARTED is not None:
        _STARTED.put((os.getpid(), index))
    return fn(*args)


def _mp_context() -> Any:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


class TaskDied(IpoaError):
    """A task's worker process died ``attempts`` times while running it."""


def run_tasks(
    fn: Callable[..., Any],
    tasks: Sequence[tuple[Any, ...]],
    workers: int | None = None,
    client: Any = None,
    max_attempts: int = 3,
) -> Iterator[tuple[int, Any, int]]:
    """Run ``fn(*task)`` for every task in the house pool, yielding results as they come.

    The one pool of ipoa: ``plan_many``, ``ipoa paper``'s IP-count study use it. ``fn`` must
    be a module-level function (it is pickled by reference), its tasks and results picklable.

    Args:
        fn: The function.
        tasks: Its argument tuples.
        workers: Local worker processes (default: :func:`default_workers`; never more than
            there are tasks). Ignored with ``client``.
        client: A ``dask.distributed.Client``: run the tasks on its cluster instead.
        max_attempts: Local pool: times a task is started before a worker process dying under
            it is reported (as a :class:`TaskDied` value) rather than retried.

    Yields:
        ``(index, value, attempts)``: the task's index in ``tasks``, ``fn``'s return value
        (or a :class:`TaskDied` / Dask's ``KilledWorker`` exception when its worker died too
        often), and how many times it was started (1 on Dask, which retries by itself).
        An exception raised by ``fn`` itself is raised here.
    """
    if client is not None:
        yield from _dask_tasks(fn, tasks, client)
        return
    workers = default_workers() if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError("workers", workers, "must be an integer >= 1 (local worker processes)")
    yield from _local_tasks(fn, tasks, workers, max_attempts)


def _local_tasks(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], workers: int, max_attempts: int) -> Iterator[tuple[int, Any, int]]:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = _mp_context()
    attempts = [0] * len(tasks)
    pending = list(range(len(tasks)))
    idle_rounds = 0
    while pending:
        if idle_rounds >= max_attempts:
            raise IpoaError(f"the worker processes died {idle_rounds} times in a row before finishing or starting any task")
        started = context.SimpleQueue()  # put() writes at once: a worker that dies right after has said it
        running: dict[int, int] = {}  # worker pid -> task index it last started
        broken = False
        pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=context, initializer=_worker_init, initargs=(started,))
        try:
            futures = {pool.submit(_run_task, fn, i, tasks[i]): i for i in pending}
            waiting = set(futures)
            finished: set[int] = set()

            while waiting:
                done, waiting = wait(waiting, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(started, running, attempts)
                for future in done:
                    index = futures[future]
                    try:
                        value = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    finished.add(index)
                    yield index, value, max(attempts[index], 1)
            if broken:
                time.sleep(0.05)
                _drain(started, running, attempts)
        finally:  # also when the caller stops early (Ctrl-C): queued tasks are dropped, not run
            pool.shutdown(wait=True, cancel_futures=True)
        before = len(pending)
        pending = [i for i in pending if i not in finished]
        idle_rounds = idle_rounds + 1 if broken and len(pending) == before and not running else 0
        if broken:
            # Tasks that were running when a worker died, and were started too often, end here.
            for index in set(running.values()) & set(pending):
                if attempts[index] >= max_attempts:
                    pending.remove(index)
                    yield index, TaskDied(f"its worker process died {attempts[index]} times while running it"), attempts[index]
        started.close()


def _drain(started: Any, running: dict[int, int], attempts: list[int]) -> None:
    """Read the workers' "I start task i" messages: who runs what, and how often each started."""
    while not started.empty():
        pid, index = started.get()
        running[pid] = index
        attempts[index] += 1


def _dask_tasks(fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], client: Any) -> Iterator[tuple[int, Any, int]]:
    from distributed import KilledWorker, as_completed

    batch = uuid.uuid4().hex[:8]
    futures = {client.submit(fn, *task, key=f"ipoa-{batch}-{i}", pure=False): i for i, task in enumerate(tasks)}
    for future in as_completed(futures):
        index = futures[future]
        try:
            value = future.result()
        except KilledWorker as err:
            value = err
        yield index, value, 1
        future.release()


def pool_map(fn: Callable[[Any], Any], items: Sequence[Any], workers: int | None = None, client: Any = None) -> list[Any]:
    """``[fn(item) for item in items]`` in the house pool (:func:`run_tasks`), in order.

    Raises:
        TaskDied: A worker process died ``3`` times under one item.
    """
    out: list[Any] = [None] * len(items)
    for index, value, _ in run_tasks(fn, [(item,) for item in items], workers, client):
        if isinstance(value, BaseException):
            raise value
        out[index] = value
    return out


# --------------------------------------------------------------------------------------
# the batch
# --------------------------------------------------------------------------------------


def is_finished_result(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` holds a finished result: a whole result file of a plan (solved or not),
    not an error result.
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return (
        isinstance(data, dict) and data.get("format") == 1 and isinstance(data.get("success"), bool) and "error" not in data and "trajectory" in data
    )


def _row_from_result(job: SceneJob, data: Mapping[str, Any]) -> BatchRow:
    m = data.get("metrics", {})
    return BatchRow(
        job.name,
        job.source,
        "solved" if data["success"] else "unsolved",
        str(data.get("message", "")),
        m.get("plan_time_s"),
        None,
        m.get("ee_path_length"),
        m.get("joint_variation"),
        len(data.get("intermediate_points", [])),
        resumed=True,
    )


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and
    :func:`os.replace`: a reader sees the old file or the whole new one, never a part.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~_umask())  # as an ordinary write would (mkstemp makes it 0600)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def plan_many(
    scenes: Iterable[str | os.PathLike[str]] | Sequence[SceneJob],
    out_dir: str | os.PathLike[str] | None = None,
    *,
    workers: int | None = None,
    client: Any = None,
    scheduler: str | None = None,
    dt: float = 0.01,
    time_limit: float | None = None,
    resume: bool = True,
    progress: bool = False,
    max_attempts: int = 3,
) -> BatchReport:
    """Plan many scenes on every core (or a Dask cluster) and write their results.

    Args:
        scenes: Scene files, folders and JSON-lines files (see the module docstring), or
            :class:`SceneJob` values.
        out_dir: Folder for ``<name>.json`` per scene, ``summary.json`` and the histogram;
            created if missing (its parent must exist). None: nothing is written and the
            results are returned in ``BatchReport.results``.
        workers: Local worker processes (default: the cores this process may use).
        client: A ``dask.distributed.Client`` to plan on instead of the local pool.
        scheduler: The address of a Dask scheduler (``tcp://host:8786``) to connect to
            instead of ``client``.
        dt: Time step of the written trajectories [s].
        time_limit: Planning budget [s] for every scene that sets no ``time_limit`` (None:
            none); results then depend on the machine's speed and load.
        resume: Skip scenes whose result in ``out_dir`` is finished
            (:func:`is_finished_result`).
        progress: Show a progress bar (tqdm) on standard error with the counts of solved,
            unsolved and invalid scenes and an ETA.
        max_attempts: Local pool: starts of a scene before a worker process dying under it
            is recorded as an internal error.

    A script that calls it needs the usual ``if __name__ == "__main__":`` guard: the local
    workers are started by a fork server or by spawning, which import the main module.

    Returns:
        The :class:`BatchReport` (also written as ``summary.json``).

    Raises:
        InvalidInputError: Bad ``scenes`` (see :func:`collect_scenes`), ``out_dir``, ``dt``,
            ``time_limit``, ``workers``, or both ``client`` and ``scheduler``.
    """
    started_at = time.perf_counter()
    items = list(scenes)
    if not items:
        raise InvalidInputError("scenes", items, "no scene given")
    jobs = items if all(isinstance(j, SceneJob) for j in items) else collect_scenes(items)  # type: ignore[arg-type]
    dt = check_positive(dt, "dt", unit="s")
    if time_limit is not None:
        time_limit = check_positive(time_limit, "time_limit", unit="s")
    max_attempts = check_integer(max_attempts, "max_attempts", 1)
    if workers is not None:
        check_integer(workers, "workers", 1)  # local worker processes
    if client is not None and scheduler is not None:
        raise InvalidInputError("scheduler", scheduler, "give a Dask client or a scheduler address, not both")
    out = None
    if out_dir is not None:
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise InvalidInputError("out_dir", str(out), "is a file, not a folder")
        if not out.parent.is_dir():
            raise InvalidInputError("out_dir", str(out), "its parent folder does not exist")
        try:
            out.mkdir(exist_ok=True)
        except OSError as err:
            raise InvalidInputError("out_dir", str(out), f"cannot create the folder: {err.strerror or err}") from None

    rows: dict[int, BatchRow] = {}
    todo: list[int] = []
    for i, job in enumerate(jobs):
        target = out / f"{job.name}.json" if out is not None else None
        if resume and target is not None and is_finished_result(target):
            rows[i] = _row_from_result(job, json.loads(target.read_text(encoding="utf-8")))
        else:
            todo.append(i)

    own_client = None
    if scheduler is not None:
        try:
            from dask.distributed import Client
        except ImportError:
            raise InvalidInputError("scheduler", scheduler, 'needs Dask distributed: pip install "ipoa[distributed]"') from None
        try:
            own_client = client = Client(scheduler, timeout="5s")
        except (OSError, TimeoutError, ValueError) as err:
            raise InvalidInputError("scheduler", scheduler, f"cannot connect to the Dask scheduler: {err}") from None
    executor = "local" if client is None else "dask"
    n_workers = (min(workers or default_workers(), max(len(todo), 1))) if client is None else None

    if todo and client is None:  # compiled once here, so that the workers load numba's cache
        prepare_kernels(notify=(lambda message: print(f"ipoa: {message}", file=sys.stderr, flush=True)) if progress else None)
    bar = _progress_bar(len(jobs), len(rows), progress)
    counts = {status: 0 for status in STATUSES}
    for row in rows.values():
        counts[row.status] += 1
    results: dict[str, Mapping[str, Any]] = {}
    try:
        tasks = [(jobs[i], dt, time_limit) for i in todo]
        for k, value, attempts in run_tasks(plan_job, tasks, n_workers, client, max_attempts):
            i = todo[k]
            job = jobs[i]
            if isinstance(value, BaseException):  # the worker died too often under it
                status, text, summary = "internal", _dump(_error_result("internal", f"internal error: {value}")), {}
            else:
                status, text, summary = value
            if out is not None:
                write_atomic(out / f"{job.name}.json", text)
            else:
                results[job.name] = json.loads(text)
            message = summary.pop("message", None) or json.loads(text)["message"]
            rows[i] = BatchRow(job.name, job.source, status, message, **summary, attempts=attempts)
            counts[status] += 1
            if bar is not None:
                bar.set_postfix_str(
                    f"solved {counts['solved']}, unsolved {counts['unsolved']}, invalid {counts['invalid'] + counts['internal']}", refresh=False
                )
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if own_client is not None:
            own_client.close()

    report = BatchReport(
        tuple(rows[i] for i in range(len(jobs))),
        time.perf_counter() - started_at,
        executor,
        n_workers,
        results if out is None else {},
    )
    if out is not None:
        write_atomic(out / SUMMARY_FILE, json.dumps(report.to_data(), indent=1, allow_nan=False) + "\n")
        _write_histogram(report, out / HISTOGRAM_FILE)
    return report


def _progress_bar(total: int, done: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="scene", file=sys.stderr, dynamic_ncols=True, smoothing=0.1)


def _write_histogram(report: BatchReport, path: Path) -> bool:
    """Histogram of the plan times (solved and unsolved stacked); False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    groups = {status: [r.plan_time_s for r in report.rows if r.status == status and r.plan_time_s is not None] for status in ("solved", "unsolved")}
    every = groups["solved"] + groups["unsolved"]
    if not every:
        return False
    figure, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
    n_bins = max(5, min(40, int(math.sqrt(len(every))) * 2))
    low, high = min(every), max(every)
    logarithmic = low > 0 and high / low > 20  # plan times spread over decades: equal ratios per bin
    if logarithmic:
        bins: Any = np.geomspace(low, high * 1.0001, n_bins + 1)
        ax.set_xscale("log")
    else:
        bins = n_bins
    ax.hist([groups["solved"], groups["unsolved"]], bins=bins, stacked=True, label=["solved", "unsolved"], color=["tab:green", "tab:red"])
    ax.set_xlabel("plan time [s]" + (" (log scale)" if logarithmic else ""))
    ax.set_ylabel("scenes")
    ax.set_title(f"{len(every)} scenes: {len(groups['solved'])} solved")
    ax.legend()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".png")
    os.close(fd)
    try:
        figure.savefig(tmp, dpi=100)
        os.replace(tmp, path)
    finally:
        plt.close(figure)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return True


def format_report(report: BatchReport) -> str:
    """A few lines for the terminal: counts, times, the scenes not solved."""
    d = report.to_data()
    lines = [
        f"{d['scenes']} scenes: {d['solved']} solved, {d['unsolved']} unsolved, {d['invalid']} invalid"
        + (f", {d['internal']} internal errors" if d["internal"] else "")
        + (f" ({d['resumed']} already done)" if d["resumed"] else "")
        + f"; {report.wall_time_s:.1f} s on {report.executor}"
        + (f" with {report.workers} worker{'s' if report.workers != 1 else ''}" if report.workers else ""),
    ]
    if d["median_plan_time_s"] is not None:
        lines.append(f"plan time median {d['median_plan_time_s'] * 1000:.0f} ms, total {d['total_plan_time_s']:.1f} s")
    for r in report.rows:
        if r.status in ("invalid", "internal"):
            lines.append(f"  {r.name}: {r.message}")
    return "\n".join(lines)
