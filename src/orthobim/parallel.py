"""Work that splits naturally, run on Dask distributed: this process, a local cluster, or a real one.

A stage whose work falls into independent parts (the storeys of a building) hands a pure function
and the parts to :func:`map_parts`. Where the params say so, the parts run on a Dask cluster:

- ``scheduler: none`` runs them here, one after another;
- ``scheduler: local`` starts a :class:`distributed.LocalCluster` for the call, one single-threaded
  worker process per core (``workers: 0``) or ``workers`` of them, and stops it after;
- ``scheduler: tcp://HOST:8786`` (any address ``distributed.Client`` takes) sends them to a running
  cluster, whose workers must import the same orthobim, numpy and scikit-learn as this process
  (install the project on them, e.g. ``pip install -r requirements.lock`` and ``pip install -e .``).

A cluster costs seconds to start and to ship the parts to, so below ``min_points`` points in all,
or with one part, the work stays in this process. Either way the results are the parts' results
in their order, the same objects the in-process run gives: the function is pure and each part's
result depends on that part alone, so which worker ran it changes nothing.

Nothing is scheduled by hand here: distributed places, runs and gathers the tasks.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from orthobim.settings import Settings, integer, text

log = logging.getLogger("orthobim.parallel")

T = TypeVar("T")

#: What ``parallel.scheduler`` may be: none, local, or a scheduler's address.
SCHEDULER_PATTERN = r"none|local|(tcp|tls|ucx|inproc|ws|wss)://\S+"


@dataclass(frozen=True)
class Parallel(Settings):
    """Where the parts of a stage's work run (params group ``parallel``).

    Parameters
    ----------
    scheduler : str
        ``none`` (in the stage's process), ``local`` (a local cluster started for the stage) or a
        Dask scheduler's address, e.g. ``tcp://10.0.0.5:8786``.
    workers : int
        The local cluster's worker processes (one thread each); 0: one per core of the machine.
        Not used with ``none`` or an address (the cluster has its own).
    min_points : int, points
        Fewer points than this in all the parts: run them in the process (a cluster's start and
        the shipping of the parts cost more than they save).
    """

    GROUP = "parallel"

    scheduler: str = text(pattern=SCHEDULER_PATTERN, describe="none, local, or a Dask scheduler address such as tcp://10.0.0.5:8786")
    workers: int = integer(low=0, unit="processes")
    min_points: int = integer(low=0, unit="points")


def where_to_run(settings: Parallel, n_parts: int, n_points: int) -> str:
    """``"process"``, ``"local"`` or the scheduler address: where :func:`map_parts` runs ``n_parts``
    parts of ``n_points`` points in all."""
    if settings.scheduler == "none" or n_parts < 2 or n_points < settings.min_points:
        return "process"
    return settings.scheduler


def map_parts(fn: Callable[[Any], T], parts: Sequence[Any], *, settings: Parallel, n_points: int,
              what: str = "parts") -> list[T]:
    """``[fn(part) for part in parts]``, on the cluster the settings name (see the module docstring).

    ``fn`` must be picklable (a module-level function, or a :func:`functools.partial` of one) and
    pure. ``n_points`` is the size of the work, for ``min_points``; ``what`` names the parts in
    the log ("storeys").
    """
    target = where_to_run(settings, len(parts), n_points)
    if target == "process":
        return [fn(part) for part in parts]
    from distributed import Client, LocalCluster

    if target == "local":
        n_workers = min(settings.workers or os.cpu_count() or 1, len(parts))
        log.info("%d %s on a local Dask cluster of %d worker processes", len(parts), what, n_workers)
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            return _run(client, fn, parts, what)
    log.info("%d %s on the Dask cluster at %s", len(parts), what, target)
    with Client(target) as client:
        return _run(client, fn, parts, what)


def _run(client, fn, parts: Sequence[Any], what: str) -> list:
    from distributed import as_completed

    # the parts go to the workers as data of their own, not inside the task graph (a storey is
    # hundreds of MB of points: distributed warns of, and is slow with, graphs that large)
    futures = client.map(fn, client.scatter(list(parts)), pure=False)
    index = {future.key: i for i, future in enumerate(futures)}
    done = 0
    for future in as_completed(futures):
        done += 1
        log.info("%s %d of %d done (part %d)", what, done, len(futures), index[future.key])
    return client.gather(futures)
