"""Executors: who runs a study's chunks. One protocol, a registry (:data:`EXECUTORS`).

* ``local`` (default): this process, chunk after chunk, each chunk on the compiled kernel's
  threads (every core); simulation kinds, whose work is Python, run on forked worker
  processes (``concurrent.futures.ProcessPoolExecutor``), one per core.
* ``dask``: Dask distributed. ``scheduler="tcp://HOST:PORT"`` joins a running cluster
  (``dask scheduler`` / ``dask worker``; the output store must be on a file system every
  worker sees); ``workers=N`` starts a ``distributed.LocalCluster`` of N single-threaded
  worker processes listening on 127.0.0.1 only. Scheduling, retries and data transfer are
  Dask's; a task is :func:`fivelink.studies.chunk.run_chunk` on plain data (the study spec, the
  store's path and a chunk index): each worker rebuilds the model and loads the compiled
  engine from its compile cache once, and writes its chunk to the store itself, so only a
  chunk's small summary travels back.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from ..exceptions import FivelinkError, InvalidValue


@dataclass(frozen=True)
class Job:
    """What every chunk of a run shares (plain, picklable data)."""

    spec: Any  # StudySpec
    store: str
    processes: bool  # the kind's work is Python (simulations): one process per core


Done = Callable[[dict], None]


class Executor(Protocol):
    name: str

    def run(self, job: Job, chunks: Sequence[int], on_done: Done) -> None: ...

    def describe(self) -> str: ...


class LocalExecutor:
    """This machine: the kernel's threads, or forked processes for simulation kinds."""

    name = "local"

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads

    def describe(self) -> str:
        return f"local ({self.threads or os.cpu_count()} threads)"

    def run(self, job: Job, chunks: Sequence[int], on_done: Done) -> None:
        from .chunk import run_chunk

        if not job.processes or len(chunks) <= 1:
            for c in chunks:
                on_done(run_chunk(c, spec=job.spec, store=job.store, threads=self.threads))
            return
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        n = min(self.threads or os.cpu_count() or 1, len(chunks))
        with ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork")) as pool:
            futs = [pool.submit(run_chunk, c, spec=job.spec, store=job.store, threads=1) for c in chunks]
            try:
                for f in as_completed(futs):
                    on_done(f.result())
            except BaseException:
                for f in futs:
                    f.cancel()
                raise


class DaskExecutor:
    """Dask distributed: a running scheduler, or a LocalCluster of ``workers`` processes."""

    name = "dask"
    #: Why it takes no option of the command line's that it does not (said with the refusal).
    option_notes = {"threads": "Dask workers run one thread each"}

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        if (scheduler is None) == (workers is None):
            raise InvalidValue("the dask executor takes a scheduler address or a worker count")
        if workers is not None and not 1 <= workers <= 256:
            raise InvalidValue(f"--workers must be from 1 to 256, got {workers}")
        if scheduler is not None and "://" not in scheduler:
            raise InvalidValue(f"--scheduler '{scheduler}': expected tcp://HOST:PORT")
        self.scheduler, self.workers = scheduler, workers

    def describe(self) -> str:
        if self.scheduler:
            return f"dask scheduler {self.scheduler}"
        return f"dask LocalCluster ({self.workers} workers x 1 thread, 127.0.0.1)"

    def _client(self):
        import logging

        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                return Client(self.scheduler, timeout="10s"), None
            except (OSError, TimeoutError) as exc:
                raise FivelinkError(
                    f"cannot reach the Dask scheduler at {self.scheduler} ({exc}); start one "
                    "with `dask scheduler` or use --workers N"
                ) from None
        import dask
        from distributed.utils import get_mp_context

        # worker processes forked from a fork server that has imported fivelink, SciPy and
        # Dask once (spawned workers would each import them again: seconds of CPU apiece)
        with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}):
            ctx = get_mp_context()
            ctx.set_forkserver_preload(["distributed", "numpy", "scipy.stats", "xarray", "zarr",
                                        "fivelink.studies.run"])  # fmt: skip
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        return Client(cluster), cluster

    def run(self, job: Job, chunks: Sequence[int], on_done: Done) -> None:
        from distributed import as_completed

        from .chunk import run_chunk

        client, cluster = self._client()
        try:
            futs = client.map(
                run_chunk,
                list(chunks),
                spec=job.spec,
                store=job.store,
                threads=1,
                key=[f"fivelink-study-{job.spec.digest}-chunk-{c}" for c in chunks],
                retries=1,
                pure=False,
            )
            try:
                for f in as_completed(futs):
                    on_done(f.result())
            except FivelinkError:
                raise
            except Exception as exc:  # a worker's error, re-raised by Dask in this process
                raise FivelinkError(f"a study chunk failed on a Dask worker: {type(exc).__name__}: {exc}") from None
            finally:
                client.cancel(futs)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()


#: Executor name -> its factory: a callable taking, as keywords, those of the command line's
#: options it accepts (``threads``, ``scheduler``, ``workers``) and returning an
#: :class:`Executor` (``fivelink study run --executor NAME``; :func:`register_executor`).
EXECUTORS: dict[str, Callable[..., Executor]] = {"local": LocalExecutor, "dask": DaskExecutor}

#: The entry-point group through which an installed package adds executors: a name = an
#: object path of its factory, e.g. in its pyproject.toml
#: ``[project.entry-points."fivelink.executors"] slurm = "mypkg.slurm:SlurmExecutor"``.
ENTRY_POINT_GROUP = "fivelink.executors"


def register_executor(name: str, factory: Callable[..., Executor]) -> Callable[..., Executor]:
    """Add an executor under ``name`` (returns the factory: usable as a class decorator's
    call, ``register_executor("threads", ThreadExecutor)``)."""
    if not isinstance(name, str) or not name.isidentifier() or name in EXECUTORS:
        raise InvalidValue(
            f"an executor's name must be a new identifier, got {name!r} (taken: "
            f"{', '.join(sorted(EXECUTORS))})"
        )
    EXECUTORS[name] = factory
    return factory


def _installed(name: str) -> None:
    """Register the installed packages' executor ``name`` from :data:`ENTRY_POINT_GROUP`."""
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name and name not in EXECUTORS:
            try:
                EXECUTORS[name] = ep.load()
            except Exception as exc:  # an installed package's import error: one line
                raise FivelinkError(
                    f"executor '{name}' (entry point {ep.value} of {ENTRY_POINT_GROUP}) does not "
                    f"load: {type(exc).__name__}: {exc}"
                ) from None


def executor_names() -> list[str]:
    """The registered executors and those installed packages offer."""
    from importlib.metadata import entry_points

    return sorted({*EXECUTORS, *(ep.name for ep in entry_points(group=ENTRY_POINT_GROUP))})


def executor_for(scheduler: str | None = None, workers: int | None = None,
                 threads: int | None = None, *, name: str | None = None) -> Executor:  # fmt: skip
    """The executor of the CLI's options: ``name`` (a key of :data:`EXECUTORS` or of an
    installed package's :data:`ENTRY_POINT_GROUP`) given the options it accepts; without a
    name, dask for ``--scheduler`` or ``--workers``, else local."""
    from ..exceptions import UnknownName

    if scheduler is not None and workers is not None:
        raise InvalidValue("give --scheduler or --workers, not both")
    if name is None:
        name = "dask" if scheduler is not None or workers is not None else "local"
    if name not in EXECUTORS:
        _installed(name)
    if name not in EXECUTORS:
        raise UnknownName("executor", name, executor_names())
    if threads is not None:
        from ..kernel.engine import check_threads

        threads = check_threads(threads, "--threads")
    given = {k: v for k, v in (("scheduler", scheduler), ("workers", workers),
                               ("threads", threads)) if v is not None}  # fmt: skip
    factory = EXECUTORS[name]
    takes = _keywords(factory)
    refused = [k for k in given if takes is not None and k not in takes]
    if refused:
        note = getattr(factory, "option_notes", {}).get(refused[0])
        why = f"; {note}" if note else ""
        raise InvalidValue(
            f"the {name} executor takes no --{refused[0]}{why} (it takes: "
            f"{', '.join(f'--{k}' for k in sorted(takes or ())) or 'no options'})"
        )
    return factory(**given)


def _keywords(factory: Callable) -> set[str] | None:
    """The keyword parameters ``factory`` accepts (None: any, it takes ``**kwargs``)."""
    import inspect

    params = inspect.signature(factory).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
