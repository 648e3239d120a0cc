"""Running many sweep runs: on a Dask cluster (local or remote) or one after the other here.

:func:`run_specs` reads what the cache already holds, sends the rest to the workers with the
system archive (scattered once, checked on the worker by its digest) and stores each record in
the cache as it arrives, so an interrupted or killed sweep keeps every finished run and a
re-run resumes. Workers are processes with one thread each: pythonfmu FMUs share the
interpreter of the process that loads them (docs/THIRD_PARTY_TOOLS.md), so threads would serialise on the
GIL and share FMU module state.
"""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from .cache import read_cached, write_record
from .specs import RunSpec
from .worker import SystemArchive, evaluate, extraction_folder

StopRequest = Callable[[], str | None]


def _ignore_interrupts() -> None:
    """Ctrl-C in a terminal reaches the whole process group. The client stops the sweep (it
    cancels what is pending and exits 130); a worker that died of the same Ctrl-C would instead
    lose the archive scattered to it and turn the stop into cancelled futures."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _interrupt_plugin() -> Any:
    from distributed.diagnostics.plugin import WorkerPlugin

    class IgnoreInterrupts(WorkerPlugin):
        name = "nibble-ignore-interrupts"

        def setup(self, worker: Any) -> None:  # every worker, also one a nanny restarts
            _ignore_interrupts()

    return IgnoreInterrupts()


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client``: on ``scheduler`` if given, else on a new local cluster of
    ``workers`` (default: the machine's cores) single-threaded worker processes."""
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        from .scheduler import connect_client

        with connect_client(scheduler) as client:  # a one-line error when no scheduler answers there
            yield client
        return
    n = workers or os.cpu_count() or 1
    with (
        tempfile.TemporaryDirectory(prefix="nibble-dask-") as scratch,  # removed however the sweep ends
        dask.config.set({"temporary-directory": scratch}),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: several sweeps may run on one machine
            silence_logs=logging.ERROR,
            local_directory=scratch,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.register_plugin(_interrupt_plugin())
        yield client


def _progress_bar(total: int, done: int, description: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=description, unit="run", disable=not enabled, leave=True)


def _archives(specs: Sequence[RunSpec]) -> dict[str, SystemArchive]:
    """The archive of each system the specs run, by the spec's SSP path."""
    return {path: SystemArchive.of(path) for path in dict.fromkeys(s.ssp for s in specs)}


def run_specs(
    specs: Sequence[RunSpec],
    cache_dir: Path | str,
    client: Any | None = None,
    progress: bool = True,
    description: str = "runs",
    should_stop: StopRequest | None = None,
) -> list[dict[str, Any]]:
    """Records of ``specs`` in order (``cached`` says whether a record came from the cache).

    Runs not in the cache go to ``client`` (a ``distributed.Client``) or, with None, run one
    after the other in this process; each record is stored in ``cache_dir`` as it arrives.
    ``should_stop`` (e.g. ``nibble.interrupts.StopOnSignals``) is asked between records and by
    the runs in this process; a stop raises master.errors.RunInterruptedError, with every record
    received so far in the cache.
    """
    cache_dir = Path(cache_dir)
    records: list[dict[str, Any] | None] = []
    for spec in specs:
        cached = read_cached(cache_dir, spec)
        records.append(None if cached is None else {**cached, "cached": True})
    todo: dict[str, list[int]] = {}  # the same run twice in one sweep is computed once
    for i, record in enumerate(records):
        if record is None:
            todo.setdefault(specs[i].key, []).append(i)
    bar = _progress_bar(len(specs), len(specs) - sum(map(len, todo.values())), description, progress)

    def arrived(record: dict[str, Any]) -> None:
        spec = specs[todo[record["key"]][0]]
        write_record(cache_dir, spec, record)
        for i in todo[record["key"]]:
            records[i] = {**record, "cached": False}
            bar.update(1)

    try:
        archives = _archives([specs[i[0]] for i in todo.values()])
        if client is None:
            with extraction_folder():
                for indices in todo.values():
                    _stop_if_asked(should_stop)
                    spec = specs[indices[0]]
                    arrived(evaluate(spec, archives[spec.ssp], should_stop))
        elif todo:
            _run_on_cluster(client, [specs[i[0]] for i in todo.values()], archives, arrived, should_stop)
    finally:
        bar.close()
    return [r for r in records if r is not None]


def _stop_if_asked(should_stop: StopRequest | None) -> None:
    from master.errors import RunInterruptedError

    reason = should_stop() if should_stop is not None else None
    if reason:
        raise RunInterruptedError(reason)


#: How often a study ships its system again after the cluster lost a run's input (a worker
#: holding the only copy of the archive died) before it fails.
CLUSTER_ATTEMPTS = 3


def _run_on_cluster(
    client: Any,
    specs: Sequence[RunSpec],
    archives: dict[str, SystemArchive],
    arrived: Any,
    should_stop: StopRequest | None,
) -> None:
    """Every spec's record through ``arrived``; the runs a lost worker took their input with are
    submitted again with the archive shipped again, up to `CLUSTER_ATTEMPTS` times."""
    import warnings
    from concurrent.futures import CancelledError

    from distributed import wait

    from master.errors import RunInterruptedError

    received: set[str] = set()

    def one_round(remaining: Sequence[RunSpec]) -> None:
        # Keys unique to this retry: a study that calls again (calibration, one call per
        # iteration) must not reuse the key of data or a task the scheduler may still be forgetting.
        call = uuid.uuid4().hex[:12]
        shipped = {path: client.scatter(a, broadcast=True, hash=False) for path, a in archives.items()}
        pending = {
            client.submit(evaluate, s, shipped[s.ssp], key=f"nibble-run-{s.key}-{call}", pure=False)
            for s in remaining
        }
        try:
            while pending:
                try:  # a short wait, so that a stop request is seen promptly
                    done, pending = wait(pending, timeout=0.25, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for future in done:
                    record = future.result()
                    received.add(record["key"])
                    arrived(record)
                    future.release()  # a result the client holds need not be recomputed if its worker dies
                _stop_if_asked(should_stop)
        except BaseException as error:
            client.cancel(list(pending))
            reason = should_stop() if should_stop is not None else None
            if reason and not isinstance(error, RunInterruptedError):
                # what the cluster does while it stops (a worker gone, futures cancelled) is the stop
                raise RunInterruptedError(reason) from error
            raise

    for attempt in range(1, CLUSTER_ATTEMPTS + 1):
        remaining = [s for s in specs if s.key not in received]
        try:
            one_round(remaining)
            return
        except CancelledError:  # Dask: the run's input (the scattered archive) is gone
            if attempt == CLUSTER_ATTEMPTS:
                raise
            lost = sum(s.key not in received for s in remaining)
            warnings.warn(
                f"the cluster lost the input of {lost} runs (a worker died): shipping the system again"
                f" and resubmitting them (attempt {attempt + 1} of {CLUSTER_ATTEMPTS})",
                stacklevel=2,
            )
