"""kneestab build: compile every variant's kernels, dynamics and variational equation into
the cache."""
from __future__ import annotations

from kneestab.cli._bar import Progress, echo


def add_arguments(parser) -> None:
    """build has no options of its own."""


def run(args) -> int:
    """Run ``kneestab build``; returns the exit status. Progress (a variant's kernels, then
    its dynamics, each compiled unless the cache has them) on stderr, the result of each
    variant on stdout."""
    from kneestab._progress import Steps
    from kneestab.kernels import artefacts, backend_for, dynamics_for, variational_for
    variants = artefacts().variants
    with Progress("build") as progress:
        # a compile takes about as long for each part
        plan = Steps(progress, [(f"{v} {part}", 1) for v in variants
                                for part in ("kernels", "dynamics", "variational")])
        for variant in variants:
            plan.start(f"{variant} kernels", f"{variant}: kernels")
            be = backend_for(variant)
            where = getattr(be, "library", None)
            echo(f"{variant:20s} {be.name}" + (f" ({where})" if where else ""))
            plan.start(f"{variant} dynamics", f"{variant}: dynamics (Eq. 10)")
            dynamics_for(variant)  # Eq. 10 for simulation, compiled likewise
            plan.start(f"{variant} variational", f"{variant}: variational equation")
            variational_for(variant)  # for the Floquet optimum
        plan.finish("done")
    return 0
