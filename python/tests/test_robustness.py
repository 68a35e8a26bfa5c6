"""The basin and the rough-ground walks: in-process, split in chunks, and on a Dask cluster,
always the same arrays; the physics of each (the fixed point converges, rough ground fails)."""

import socket
import time

import numpy as np
import pytest

import biped
from biped._robustness import assemble_basin, assemble_passage, basin_request, passage_request

BASIN = dict(grid=(5, 5), steps=30)
MFPT = dict(sigmas=(0.0, 0.02), trials=6, max_steps=40, seed=3)


def test_the_basin_holds_the_fixed_point_and_splits_exactly(three_link, designed):
    whole = biped.basin(three_link, designed, **BASIN)
    assert whole.classes.shape == (5, 5)
    # The centre cell is the fixed point itself: it converges in one step.
    assert whole.x[2] == pytest.approx(whole.fixed_point[0], abs=1e-12) and whole.y[2] == pytest.approx(whole.fixed_point[1], abs=1e-12)
    assert whole.classes[2, 2] == biped.CONVERGED and whole.steps[2, 2] == 1
    # Farther out, starts take longer to converge or do not.
    assert whole.steps[0, 0] > 1 or whole.classes[0, 0] != biped.CONVERGED
    assert 0 < whole.fraction <= 1
    request = basin_request(three_link, designed, **BASIN)
    parts = [request.compute(list(range(k, request.cells, 4))) for k in range(4)][::-1]
    split = assemble_basin(request, parts)
    assert np.array_equal(split.classes, whole.classes) and np.array_equal(split.steps, whole.steps)
    assert np.array_equal(split.distance, whole.distance, equal_nan=True)


def test_rough_ground_walks_split_exactly_and_smooth_ground_does_not_fail(three_link, designed):
    whole = biped.mfpt(three_link, designed, **MFPT)
    assert not whole.fell[0].any() and (whole.steps[0] == 40).all()
    assert whole.estimates[0]["mean_steps"] == 40
    request = passage_request(three_link, designed, **MFPT)
    split = assemble_passage(request, [request.compute([u]) for u in reversed(range(request.units))])
    assert np.array_equal(split.steps, whole.steps) and np.array_equal(split.fell, whole.fell)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_local_dask_cluster_computes_the_same_basin_and_mfpt(three_link, designed):
    distributed = pytest.importorskip("dask.distributed")
    import biped.distributed as bd

    started = time.perf_counter()
    local_basin = biped.basin(three_link, designed, **BASIN)
    local_mfpt = biped.mfpt(three_link, designed, **MFPT)
    in_process = time.perf_counter() - started
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", scheduler_port=_free_port(), dashboard_address=None
    )
    try:
        with distributed.Client(cluster, timeout=60) as client:
            started = time.perf_counter()
            remote_basin = bd.basin(client, three_link, designed, chunk=4, **BASIN)
            remote_mfpt = bd.mfpt(client, three_link, designed, chunk=3, **MFPT)
            on_cluster = time.perf_counter() - started
    finally:
        cluster.close(timeout=30)
    assert np.array_equal(remote_basin.classes, local_basin.classes)
    assert np.array_equal(remote_basin.steps, local_basin.steps)
    assert np.array_equal(remote_basin.distance, local_basin.distance, equal_nan=True)
    assert np.array_equal(remote_mfpt.steps, local_mfpt.steps) and np.array_equal(remote_mfpt.fell, local_mfpt.fell)
    print(f"\nin process {in_process:.3f} s; on a 2-worker LocalCluster {on_cluster:.3f} s")


def test_pushes_bracket_the_largest_impulse_and_split_exactly(three_link, designed):
    from biped._robustness import assemble_push, push_request

    options = dict(phases=[0.25, 0.75], steps=20)
    whole = biped.push(three_link, designed, **options)
    # A forward push early in the step is survived up to a finite impulse, which fails.
    assert 0 < whole.forward[0] < whole.forward_failed_at[0] < whole.max_impulse
    assert (whole.forward >= 0).all() and (whole.backward >= 0).all()
    for survived, failed in ((whole.forward, whole.forward_failed_at), (whole.backward, whole.backward_failed_at)):
        failing = ~np.isnan(failed)
        assert (failed[failing] - survived[failing] <= whole.resolution * (1 + 1e-9)).all()
    request = push_request(three_link, designed, **options)
    split = assemble_push(request, [request.compute([u]) for u in (3, 1, 2, 0)])
    assert np.array_equal(split.forward, whole.forward) and np.array_equal(split.backward, whole.backward)
    with pytest.raises(ValueError, match="no mass on a body other than its legs"):
        biped.push(biped.Robot("compass_gait"), slope=0.05, point="torso", phases=1)
