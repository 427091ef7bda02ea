"""Running a study on ``dask.distributed``: a local cluster by default, any cluster by address.

The points are drawn here, once (``sampling``), split into chunks of ``study.chunk`` sets, and
each chunk is one task (``screen.screen``: one ``with_params`` + ``evaluate`` per set and
variant, so a task of 256 sets takes about a second and the scheduler's ~1 ms per task is
noise). Workers load the compiled kernels through the per-user compile cache the first time a
task needs them (compiled once per machine; a worker on a machine without them compiles under
the cache's lock). Results come back here and are stored as they arrive (``store``), so a
study interrupted at any point resumes with the chunks it lacks, and a worker lost mid-task
costs only that task, which Dask runs again elsewhere; the store takes each chunk once.

With no ``client`` and no ``scheduler``, a ``LocalCluster`` of one single-threaded worker
process per core (processes, not threads: the kernels are called from Python, which holds the
GIL between calls) is started and stopped around the study. ``scheduler="tcp://host:8786"``
runs on an existing cluster, e.g. one started by dask-jobqueue on SLURM or PBS (README).

A scheduler address is trusted code execution in both directions: the client sends pickled
tasks that the workers run, and the workers' results come back pickled and are unpickled here,
so whoever runs the scheduler or a worker can run code in this process, and whoever can reach
an open scheduler can run code on its workers. Connect only to a cluster you (or your site)
run, and across machines use TLS: ``tls://host:8786`` with a :class:`Remote` whose
``security`` is a ``distributed.Security`` (``remote(address, tls_ca_file=...,
tls_client_cert=..., tls_client_key=...)``; the CLI's ``--tls-*`` options or the study file's
``[scheduler]`` table), which requires encryption and checks both sides' certificates against
the CA. A ``tls://`` address without certificates, or certificates with a ``tcp://`` address,
is an error rather than a silent downgrade. What is stored is data only (``store``: Parquet and
JSON, never a pickle).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from kneestab import config
from kneestab._progress import ProgressFn, checked, report
from kneestab.errors import InputError
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.screen import columns, plausibility_columns, screen
from kneestab.studies.explore.store import Store, open_store
from kneestab.studies.explore.study import TLS_OPTIONS, Study

logger = logging.getLogger("kneestab")


@dataclass(frozen=True)
class RunInfo:
    """What a run did: chunks computed now and found stored, its time, where it ran."""
    store: Store
    computed: int
    resumed: int
    seconds: float
    workers: int
    dashboard: str | None

    sets_computed: int = 0

    @property
    def sets_per_second(self) -> float:
        """Parameter sets computed in this run per second of it (start-up included)."""
        return self.sets_computed / self.seconds if self.seconds > 0 else float("nan")


def explore(study: Study, out, *, client=None, scheduler: str | None = None,
            workers: int | None = None, dashboard: bool = True, overwrite: bool = False,
            progress: ProgressFn | None = None, stop_after: int | None = None,
            _task=screen) -> RunInfo:
    """Run ``study`` into the store at ``out`` (resuming it if it holds this study).

    ``client``: a ``dask.distributed.Client`` to use; else ``scheduler`` (an address, or a
    :class:`Remote` with its TLS security: :func:`remote`) to connect to (trusted code
    execution in both directions: module docstring); else a ``LocalCluster`` of ``workers`` processes (default: one per core).
    ``dashboard``: whether the local cluster serves Dask's dashboard (its link is logged and
    in ``RunInfo.dashboard``). ``stop_after``: compute at most this many chunks now (the rest
    on a later run). ``progress(done, total, message)`` counts parameter sets.
    """
    progress = checked(progress)
    unit = unit_points(study)
    plausibility = plausibility_columns(study.variants)
    store = open_store(out, study, columns(study, plausibility), len(unit),
                       overwrite=overwrite)
    done = store.done()
    todo = [i for i in range(store.chunks) if i not in done]
    if stop_after is not None:
        todo = todo[:max(0, int(stop_after))]
    total = store.total_sets
    sets_done = sum(len(store.chunk_sets(i)) for i in done)
    start = time.perf_counter()
    if not todo:
        report(progress, total, total, "every chunk is stored already")
        return RunInfo(store, 0, len(done), 0.0, 0, None)
    with connect(client, scheduler, workers, dashboard) as dask_client:
        from dask.distributed import as_completed
        n_workers = len(dask_client.scheduler_info().get("workers", {}))
        link = dask_client.dashboard_link if dashboard else None
        if link:
            logger.info("explore: Dask dashboard at %s", link)
        # the study goes with each task (a few kB), not scattered: scattered data lost with
        # the only worker holding it cannot be recomputed, and the whole run would fail
        futures = {}
        for index in todo:
            sets = store.chunk_sets(index)
            future = dask_client.submit(_task, study, sets.start, unit[sets.start:sets.stop],
                                        plausibility, key=f"kneestab-{study.digest[:12]}-"
                                        f"chunk-{index}", retries=2)
            futures[future] = index
        report(progress, sets_done, total, f"{len(todo)} chunks on {n_workers} worker(s)"
               + (f"; Dask dashboard at {link}" if link else ""))
        computed = 0
        # on this client's loop: as_completed's default is the current client's (another one
        # inside a `with Client(...)`), and a result lost with its worker and recomputed
        # then fails ("bound to a different event loop")
        for future in as_completed(futures, loop=dask_client.loop):
            index = futures[future]
            store.write(index, future.result())
            future.release()
            computed += 1
            sets_done += len(store.chunk_sets(index))
            rate = sets_done / max(time.perf_counter() - start, 1e-9)
            report(progress, sets_done, total, f"chunk {index} stored "
                   f"({computed}/{len(todo)}; {rate:.0f} sets/s)")
    return RunInfo(store, computed, len(done), time.perf_counter() - start, n_workers, link,
                   sum(len(store.chunk_sets(i)) for i in todo))


#: how long to wait for the scheduler (the TLS handshake included)
CONNECT_TIMEOUT = "20s"


@dataclass(frozen=True)
class Remote:
    """A scheduler to connect to: its ``address`` and, for ``tls://``, the
    ``distributed.Security`` to connect with (``remote`` builds both, checked)."""
    address: str
    security: object | None = None

    @property
    def tls(self) -> bool:
        return self.address.startswith("tls://")


def _scheme(address: str) -> str:
    return address.split("://", 1)[0].lower() if "://" in address else "tcp"


def remote(address: str, *, security=None, tls_ca_file=None, tls_client_cert=None,
           tls_client_key=None) -> Remote:
    """The :class:`Remote` of ``address`` with TLS from ``security`` (a
    ``distributed.Security``) or the certificate files (CA, this client's certificate and,
    unless inside the certificate file, its key; all PEM).

    Raises ``InputError``: a ``tls://`` address without certificates, certificates with
    another scheme, a CA without a client certificate or the other way round (Dask's TLS
    checks both sides), a file that cannot be read.
    """
    if not isinstance(address, str) or not address.strip():
        raise InputError(f"scheduler address {address!r}: give tcp://host:8786 or "
                         "tls://host:8786")
    address = address.strip()
    scheme = _scheme(address)
    files = dict(zip(TLS_OPTIONS, (tls_ca_file, tls_client_cert, tls_client_key)))
    given = {k: v for k, v in files.items() if v is not None}
    if security is not None and given:
        raise InputError("give the scheduler's TLS either as a distributed.Security or as "
                         "certificate files, not both")
    if scheme not in ("tcp", "tls"):
        raise InputError(f"scheduler address {address}: kneestab connects over tcp:// or "
                         "tls:// only")
    if security is None and given:
        for key, value in given.items():
            path = Path(value).expanduser()
            try:
                with open(path, "rb"):
                    pass
            except OSError as exc:
                raise InputError(f"{key} {value}: cannot read it "
                                 f"({exc.strerror or exc})") from None
            given[key] = str(path)
        missing = [k for k in ("tls_ca_file", "tls_client_cert") if k not in given]
        if missing:
            raise InputError(f"TLS needs the CA file and this client's certificate: "
                             f"{' and '.join(missing)} missing (--tls-ca-file, --tls-cert; "
                             "--tls-key unless the key is inside the certificate file)")
        from distributed import Security
        security = Security(require_encryption=True, **given)
    if scheme == "tls" and security is None:
        raise InputError(f"scheduler address {address} is TLS: give the certificates "
                         "(--tls-ca-file, --tls-cert, --tls-key, or the study file's "
                         "[scheduler] table)")
    if scheme == "tcp" and security is not None:
        raise InputError(f"TLS certificates given for the unencrypted address {address}: "
                         f"use tls://{address.split('://', 1)[-1]} (or leave the "
                         "certificates out)")
    return Remote(address, security)


class connect:
    """The Dask client to run on (``explore``'s ``client``, ``scheduler``, ``workers``,
    ``dashboard``), as a context manager that closes only what it opened."""

    def __init__(self, client, scheduler, workers, dashboard):
        self.client, self.scheduler, self.workers = client, scheduler, workers
        self.dashboard = dashboard
        self._opened = []

    def __enter__(self):
        if self.client is not None:
            return self.client
        import dask
        from dask.distributed import Client, LocalCluster
        if self.scheduler:
            where = (self.scheduler if isinstance(self.scheduler, Remote)
                     else remote(self.scheduler))
            hint = ("; with TLS, are the CA and the certificates the cluster's?"
                    if where.tls else "")
            try:
                client = Client(where.address, timeout=CONNECT_TIMEOUT,
                                **({"security": where.security} if where.security else {}))
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError(f"cannot reach the Dask scheduler at {where.address} "
                                 f"({type(exc).__name__}: {exc}); is it running? (dask "
                                 "scheduler, or dask-jobqueue's cluster.scheduler_address)"
                                 f"{hint}") from None
            self._opened.append(client)
            return client
        n = self.workers if self.workers is not None else config.CORES
        if n < 1:
            raise InputError(f"workers = {n}: give at least 1")
        # Dask's statistical profiler samples each worker's stack every 10 ms; the screen
        # is many short Python calls, and it cost 18 % of the throughput (measured: 256 vs
        # 311 sets/s on 2 workers). The workers take the config of the process starting them.
        # Without the dashboard the scheduler still serves /health and /metrics, on 8787 by
        # default (warning "Port 8787 is already in use" beside another cluster): any free port.
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":8787" if self.dashboard else None,
                                   scheduler_kwargs=None if self.dashboard else
                                   {"dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.ERROR)
        self._opened.append(cluster)
        client = Client(cluster)
        self._opened.append(client)
        return client

    def __exit__(self, *exc):
        for thing in reversed(self._opened):
            thing.close()
        return False
