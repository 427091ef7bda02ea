"""Fixtures of the explore tests: the tiny study, its store computed once on a one-worker
local cluster (``explore``'s own), and a two-worker process cluster shared by the tests that
need one (starting a cluster and loading the kernels in its workers costs seconds)."""
from __future__ import annotations

import contextlib
import logging
import socket
import tomllib

import pytest

from kneestab.studies.explore import explore, study_from_dict
from tests.studies.explore.support import TINY


@pytest.fixture(scope="session")
def tiny():
    return study_from_dict(tomllib.loads(TINY))


@pytest.fixture(scope="session")
def reference(tiny, tmp_path_factory):
    """The store of the tiny study, run by ``explore`` on its own one-worker LocalCluster
    while Dask's default port 8787 is taken: without the dashboard no port is asked for
    (else Dask warns "Port 8787 is already in use", an error here)."""
    out = tmp_path_factory.mktemp("explore") / "reference"
    with _port_taken(8787):
        info = explore(tiny, out, workers=1, dashboard=False)
    assert (info.computed, info.resumed, info.workers) == (5, 0, 1)
    return out


@contextlib.contextmanager
def _port_taken(port: int):
    """Hold ``port`` (if someone else does already, it is taken all the same)."""
    with socket.socket() as sock:
        try:
            sock.bind(("0.0.0.0", port))
            sock.listen()
        except OSError:
            pass
        yield


@pytest.fixture(scope="session")
def client2():
    """A client of a LocalCluster of two single-threaded worker processes."""
    from dask.distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR,
                      # not the scheduler's default 8787: parallel tests have clusters too
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster, \
            Client(cluster) as client:
        client.wait_for_workers(2, timeout=120)
        yield client
