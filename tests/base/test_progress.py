"""The progress helpers of the base layer: weighted steps with the total known up front, parts
of a larger job, details that keep their step's count (kneestab/_progress.py)."""
from __future__ import annotations

import logging

import pytest

from kneestab._progress import Steps, checked, part, print_progress, report


def recorder():
    calls = []
    return calls, lambda d, n, m: calls.append((d, n, m))


def test_steps_weigh_by_cost_and_count_skipped_steps():
    calls, fn = recorder()
    plan = Steps(fn, [("a", 1.0), ("b", 12.0), ("c", 0.0)])   # tenths; at least one each
    assert plan.total == 10 + 120 + 1
    plan.start("a", "step a")
    plan.start("c", "step c")                                    # b skipped
    plan.finish("done")
    assert calls == [(0, 131, "step a"), (130, 131, "step c"), (131, 131, "done")]


def test_steps_never_go_back_and_refuse_a_step_planned_twice():
    calls, fn = recorder()
    plan = Steps(fn, [("a", 1), ("b", 1)])
    plan.start("b")
    plan.start("a")          # out of order: done stays
    assert [d for d, _, _ in calls] == [10, 10]
    with pytest.raises(ValueError, match="planned twice"):
        Steps(fn, [("a", 1), ("a", 2)])


def test_details_keep_the_count_and_extend_the_message():
    calls, fn = recorder()
    plan = Steps(fn, [("solve", 5), ("after", 1)])
    detail = plan.start("solve", "Floquet optimum (IPOPT)", advance=False)
    detail(7, 3000, "IPOPT iteration 7")
    assert calls[-1] == (0, 60, "Floquet optimum (IPOPT): IPOPT iteration 7")
    counted = plan.start("after", "sweep", advance=True)
    counted(1, 2, "half")
    assert calls[-1] == (55, 60, "sweep: half")


def test_within_scales_a_study_and_leaves_its_end_to_the_job():
    calls, fn = recorder()
    plan = Steps(fn, [("first", 1), ("study", 10), ("last", 1)])
    inner = Steps(plan.within("study", "HJ bi (2/4): "), [("x", 3), ("y", 7)])
    inner.start("x", "x")
    inner.start("y", "y")
    inner.finish("study done")                 # left out: "last" follows at that count
    plan.start("last", "last")
    plan.finish()
    assert calls == [(10, 120, "HJ bi (2/4): x"), (40, 120, "HJ bi (2/4): y"),
                     (110, 120, "last"), (120, 120, "done")]


def test_nothing_is_called_without_progress_and_the_logger_hears_each_step(caplog):
    plan = Steps(None, [("a", 1)])
    with caplog.at_level(logging.INFO, logger="kneestab"):
        assert plan.start("a", "step a") is None
        plan.finish()
    assert [r.getMessage() for r in caplog.records] == ["step a (0/10)", "done (10/10)"]
    assert part(None, 0, 1, 1) is None


def test_checked_and_report():
    assert checked(None) is None and checked(False) is None
    assert checked(True) is print_progress
    with pytest.raises(Exception, match="progress must be"):
        checked(3)
    calls, fn = recorder()
    report(fn, 1, 2, "half")
    assert calls == [(1, 2, "half")]
