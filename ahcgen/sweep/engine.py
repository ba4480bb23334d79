"""Runs a campaign's points on Dask distributed: a LocalCluster of one single-threaded
worker process per core (or ``workers``), or an existing cluster at ``scheduler``
(``dask scheduler`` + ``dask worker``).  Dask schedules, ships and retries: the shared
part of every run (robot, package files, constants) is scattered once and each worker
fetches it once; a task whose worker dies is run again on another (up to Dask's
``distributed.scheduler.allowed-failures``, then it is a row with status ``error``).
Rows reach ``on_row`` on the driver as runs finish, in any order."""
from __future__ import annotations

import logging
import os
from contextlib import contextmanager

from .runner import ERROR, Shipped, run_point


#: Dask's statistical profiler samples every worker thread's stack each 10 ms, its GIL
#: monitor runs each 1 ms, the nanny reads the worker's memory each 100 ms and every
#: process polls its system counters each 500 ms: together about 12 % of a core for one
#: idle worker (its nanny and the scheduler), measured on this project's machine, and 2 %
#: with these settings.  Set in the LocalCluster's processes (the user's own setting wins);
#: set the same variables for `dask scheduler` and `dask worker` (docs/sweep.md).
QUIET_CLUSTER = {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False",
                 "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__GIL__ENABLED": "False",
                 "DASK_DISTRIBUTED__WORKER__MEMORY__MONITOR_INTERVAL": "1s",
                 "DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL": "2s",
                 "DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL": "500ms"}


@contextmanager
def client_for(scheduler: str | None = None, workers: int | None = None):
    """A distributed Client: connected to ``scheduler``, or to a fresh LocalCluster (no
    dashboard, random ports) that is closed on exit."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        client = Client(scheduler, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    for key, value in QUIET_CLUSTER.items():  # inherited by the worker processes; the user's setting wins
        os.environ.setdefault(key, value)
    dask.config.refresh()
    # no dashboard; the scheduler's own HTTP routes on a random port (8787 may be another's)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
                           silence_logs=logging.ERROR, scheduler_port=0)
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close()


def run_points(client, shipped: Shipped, points: list[dict], on_row, progress=None) -> int:
    """Run ``points`` (dicts with ``run``, ``seed`` and the varied inputs) on ``client``;
    ``on_row(row)`` for each as it finishes, ``progress(n)`` after each.  Returns the number
    of rows."""
    import uuid

    from distributed import as_completed

    if not points:
        return 0
    [shared] = client.scatter([shipped], broadcast=False, hash=False)
    token = uuid.uuid4().hex[:8]  # task keys unique to this call
    futures = {}
    for p in points:
        values = {k: v for k, v in p.items() if k not in ("run", "seed")}
        fut = client.submit(run_point, shared, p["run"], values, p["seed"], key=f"ahcgen-run-{p['run']}-{token}",
                            pure=False, retries=0)
        futures[fut] = p
    done = 0
    for fut in as_completed(futures):
        p = futures.pop(fut)
        try:
            row = fut.result()
        except Exception as exc:  # the task could not be run (its workers kept dying: KilledWorker)
            values = {k: v for k, v in p.items() if k not in ("run", "seed")}
            row = {"run": p["run"], **values, "seed": p["seed"], "status": ERROR,
                   "reason": f"{type(exc).__name__}: {exc}", "wall_seconds": float("nan")}
        fut.release()
        on_row(row)
        done += 1
        if progress is not None:
            progress(1)
    return done


__all__ = ["client_for", "run_points"]
