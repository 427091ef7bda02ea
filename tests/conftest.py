"""Shared fixtures: the runtime model and the SymPy side of the same variant."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab import kernels as backend


@pytest.fixture(scope="session")
def model():
    return kneestab.Model(knee="hinge", flexor="mono")


@pytest.fixture(scope="session")
def variant():
    from derivations.variant import Variant
    return Variant("hinge", "mono")


@pytest.fixture(scope="session")
def compiled():
    return backend.CompiledBackend(backend.build_library(backend.artefacts(), "hinge_mono"))


@pytest.fixture(scope="session")
def interpreter():
    return backend.InterpreterBackend(backend.artefacts())


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_states(model, rng, n, v_scale=1.0):
    """Random (X, V, FG) inside the valid range, away from the straight knee."""
    lo, hi = model.valid_range
    X = rng.uniform(0.55, hi - 0.012, n)
    V = rng.uniform(-v_scale, v_scale, n)
    FG = rng.uniform(100.0, 1500.0, n)
    return X, V, FG
