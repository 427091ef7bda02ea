"""kneestab build: compile every variant's kernels and dynamics into the cache."""
from __future__ import annotations


def add_arguments(parser) -> None:
    """build has no options of its own."""


def run(args) -> int:
    """Run ``kneestab build``; returns the exit status."""
    from kneestab.kernels import artefacts, backend_for, dynamics_for
    for variant in artefacts().variants:
        be = backend_for(variant)
        where = getattr(be, "library", None)
        print(f"{variant:20s} {be.name}" + (f" ({where})" if where else ""), flush=True)
        dynamics_for(variant)  # Eq. 10 for simulation, compiled likewise
    return 0
