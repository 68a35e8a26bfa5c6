"""The overhead of running a robustness sweep on Dask rather than in process.

    python python/benchmarks/dask_overhead.py [GRID]

Computes a GRID x GRID basin slice of the three-link's designed gait (30 steps per start) in
process, then on a LocalCluster of 2 worker processes (one thread each) on 127.0.0.1, checks
the two are equal, and prints both times (cluster start-up apart) and the overhead.
"""

import socket
import sys
import time

import numpy as np

import biped
import biped.distributed as bd


def main(grid: int) -> None:
    from dask.distributed import Client, LocalCluster

    robot = biped.Robot("three_link")
    gait = biped.design(robot, speed=0.8)
    options = dict(grid=(grid, grid), steps=30)
    started = time.perf_counter()
    local = biped.basin(robot, gait, **options)
    in_process = time.perf_counter() - started
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    started = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", scheduler_port=port, dashboard_address=None)
    client = Client(cluster)
    start_up = time.perf_counter() - started
    try:
        started = time.perf_counter()
        remote = bd.basin(client, robot, gait, **options)
        on_cluster = time.perf_counter() - started
        tasks = len(bd._chunks(grid * grid, client, None, 8))
    finally:
        client.close()
        cluster.close()
    assert np.array_equal(local.classes, remote.classes) and np.array_equal(local.steps, remote.steps)
    print(f"{grid}x{grid} basin, {int(local.steps.sum())} steps: in process {in_process:.2f} s; on the cluster {on_cluster:.2f} s "
          f"in {tasks} tasks (start-up {start_up:.2f} s apart); overhead {100 * (on_cluster / in_process - 1):+.1f} %")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 30)
