"""Fixtures shared by several test modules."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def dask_executor():
    """A ``concurrent.futures.Executor`` on a dask.distributed LocalCluster of 2 worker processes
    with 1 thread each, on loopback only (the ``dask`` extra; skipped without it), one per test
    module."""
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    client = distributed.Client(cluster)
    try:
        yield client.get_executor()
    finally:
        client.close()
        cluster.close()
