"""Robustness sweeps on a Dask cluster: the same call on a laptop (``LocalCluster``), over SSH,
on SLURM or PBS (dask-jobqueue) or on Kubernetes, with a ``dask.distributed.Client``.

A run is split into chunks of work units (a basin's cells, rough-ground walks); each chunk is
one task, computed on a worker by the same code as in-process (every core of the worker), and
the parts are joined by unit number. The result equals the single-machine run with the same
seed bit for bit: each unit's result depends on the unit alone.

Chunks are sized so that each task walks long enough for the scheduler's overhead (a few
milliseconds per task) to stay below a few percent, and many enough that the workers finish
together (cells far from the fixed point fail in one step, those near it walk until they
converge): ``chunk`` units per task, by default about sixteen tasks per worker core, at least
``min_chunk`` units each. Measured on 2 cores (``python/benchmarks/dask_overhead.py``): an
80 x 80 basin took 5.55 s in process and 5.74 s on a 2-worker LocalCluster in 32 tasks (+3.3 %);
with four tasks per core, +16 %."""

from __future__ import annotations

from typing import Any, List, Optional, Sequence

from ._api import GaitLike
from ._native import Robot
from ._robustness import (Basin, Passage, Push, assemble_basin, assemble_passage, assemble_push, basin_request, passage_request,
                          push_request)


def _chunks(units: int, client: Any, chunk: Optional[int], min_chunk: int) -> List[List[int]]:
    if chunk is None:
        cores = sum(client.nthreads().values()) or 1
        chunk = max(min_chunk, -(-units // (16 * cores)))
    if chunk < 1:
        raise ValueError(f"chunk must be at least 1, got {chunk}")
    return [list(range(start, min(start + chunk, units))) for start in range(0, units, chunk)]


def _run(client: Any, request: Any, chunks: Sequence[List[int]]) -> List[Any]:
    scattered = client.scatter(request, broadcast=True)
    futures = [client.submit(_compute, scattered, c, pure=False) for c in chunks]
    return client.gather(futures)


def _compute(request: Any, units: List[int]) -> Any:
    return request.compute(units)


def basin(client: Any, robot: Robot, gait: Optional[GaitLike] = None, *, chunk: Optional[int] = None, min_chunk: int = 8,
          **options: Any) -> Basin:
    """``biped.basin`` with its cells computed on ``client``'s workers, ``chunk`` cells a task."""
    request = basin_request(robot, gait, **options)
    return assemble_basin(request, _run(client, request, _chunks(request.cells, client, chunk, min_chunk)))


def mfpt(client: Any, robot: Robot, gait: Optional[GaitLike] = None, *, chunk: Optional[int] = None, min_chunk: int = 4,
         **options: Any) -> Passage:
    """``biped.mfpt`` with its walks computed on ``client``'s workers, ``chunk`` walks a task."""
    request = passage_request(robot, gait, **options)
    return assemble_passage(request, _run(client, request, _chunks(request.units, client, chunk, min_chunk)))


def push(client: Any, robot: Robot, gait: Optional[GaitLike] = None, *, chunk: Optional[int] = None, min_chunk: int = 1,
         **options: Any) -> Push:
    """``biped.push`` with its phases and directions computed on ``client``'s workers."""
    request = push_request(robot, gait, **options)
    return assemble_push(request, _run(client, request, _chunks(request.units, client, chunk, min_chunk)))
