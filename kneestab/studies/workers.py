"""The comparison's variants studied side by side in worker processes (``compare(workers=)``).

The variants are independent, so their sweeps, cycle studies and sensitivities can run in
processes of their own, the costliest first. The processes are spawned: CasADi's objects do
not survive a fork or a pickle, so each worker rebuilds its variant from knee, flexor and
parameters and runs the same code on the same numbers. Their progress comes back on a queue
and is reported as the sum of the variants' shares of the caller's ``Steps``.
"""
from __future__ import annotations

from kneestab._progress import Steps
from kneestab.core import Model

#: the progress queue of a worker process (set by ``_init_worker``)
_QUEUE = None


def _init_worker(queue) -> None:
    global _QUEUE
    _QUEUE = queue


def _worker(study, index: int, knee: str, flexor: str, params: dict, which: str,
            weights: list, t, X, V, FG, options: dict) -> tuple:
    """In a worker process: rebuild the variant, evaluate it and run ``study`` on it;
    progress goes to the parent as ``(index, done, total, message)`` on the queue."""
    model = Model(knee, flexor).with_params(**params)
    result = model.evaluate(X, V, FG, t=t)
    queue = _QUEUE
    progress = None if queue is None else (
        lambda d, n, m: queue.put((index, d, n, m)))
    plan = Steps(progress, weights)
    out = study(model, result, which, plan, t, X, V, FG, **options)
    plan.finish("")
    return out


def in_workers(study, jobs, workers: int, plan: Steps, t, X, V, FG, **options) -> None:
    """Run ``study(model, result, which, plan, t, X, V, FG, **options)`` (a module-level
    function: it is sent by name) for every ``(which, variant)`` of ``jobs`` in ``workers``
    processes, the costliest first, and set each variant's ``sweeps``, ``cycle`` and
    ``sensitivity`` from what it returns; a variant's steps in ``plan`` are
    ``"<label> sweeps"``, ``"<label> cycle"`` and ``"<label> sensitivities"``."""
    import multiprocessing
    import queue as queues
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    parts = {}   # variant -> its steps in the plan, with their weights (s)
    for which, v in jobs:
        names = [f"{v.label} {step}" for step in ("sweeps", "cycle", "sensitivities")]
        parts[which] = [(n, plan.weight[n] / 10) for n in names if n in plan.weight]
    order = sorted(range(len(jobs)), key=lambda i: -sum(w for _, w in parts[jobs[i][0]]))
    base = min(plan.offset[n] for which, _ in jobs for n, _ in parts[which])
    share = {i: 0 for i in range(len(jobs))}
    span = {i: sum(round(10 * w) for _, w in parts[jobs[i][0]]) for i in range(len(jobs))}
    context = multiprocessing.get_context("spawn")
    queue = context.Queue() if plan.progress is not None else None

    def drain(block: float) -> None:
        while queue is not None:
            try:
                i, d, n, message = queue.get(timeout=block)
            except queues.Empty:
                return
            block = 0.0
            share[i] = max(share[i], span[i] * min(d, n) // n if n else 0)
            if message:
                plan.done = max(plan.done, base + sum(share.values()))
                plan.progress(plan.done, plan.total, message)

    with ProcessPoolExecutor(workers, mp_context=context, initializer=_init_worker,
                             initargs=(queue,)) as pool:
        futures = {}
        for i in order:
            which, v = jobs[i]
            params = {k: float(x) for k, x in v.model.params.items()}
            futures[pool.submit(_worker, study, i, v.knee, v.flexor, params, which,
                                parts[which], t, X, V, FG, options)] = i
        pending = set(futures)
        try:
            while pending:
                finished, pending = wait(pending, timeout=0.0 if queue is not None else None,
                                         return_when=FIRST_COMPLETED)
                for f in finished:
                    v = jobs[futures[f]][1]
                    v.sweeps, v.cycle, v.sensitivity = f.result()
                drain(0.2)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)   # the variants not started
            raise
    drain(0.0)
