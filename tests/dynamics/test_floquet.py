"""Floquet multipliers: the frozen-time counterexample and a constant matrix (issue 4, §2)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from kneestab import InputError
from kneestab.dynamics import floquet_multipliers
from kneestab.errors import IntegrationError


def markus_yamabe(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[-1 + 1.5 * c * c, 1 - 1.5 * s * c], [-1 - 1.5 * s * c, -1 + 1.5 * s * s]])


def test_frozen_eigenvalues_negative_but_unstable():
    """Markus-Yamabe: eigenvalues (-1 +- i sqrt 7)/4 at every t; x(t) = e^{t/2}(cos t, -sin t)
    so the multipliers over T = pi are -e^{pi/2} and -e^{-pi} (their product e^{int tr A})."""
    for t in np.linspace(0, math.pi, 13):
        lam = np.linalg.eigvals(markus_yamabe(t))
        np.testing.assert_allclose(np.sort_complex(lam),
                                   np.sort_complex([(-1 - 1j * 7**0.5) / 4, (-1 + 1j * 7**0.5) / 4]),
                                   atol=1e-12)
    res = floquet_multipliers(markus_yamabe, math.pi)
    np.testing.assert_allclose(res.multipliers, [-math.exp(math.pi / 2), -math.exp(-math.pi)],
                               rtol=1e-8)
    assert not res.stable and res.spectral_radius > 1
    np.testing.assert_allclose(res.exponents.real, [0.5, -1.0], atol=1e-8)


def test_constant_matrix_gives_matrix_exponential():
    A = np.array([[0.0, 1.0], [-4.0, -0.3]])
    res = floquet_multipliers(lambda t: A, 2.5)
    np.testing.assert_allclose(res.monodromy, expm(2.5 * A), rtol=1e-9, atol=1e-12)
    want = np.exp(2.5 * np.linalg.eigvals(A))
    np.testing.assert_allclose(np.sort_complex(res.multipliers), np.sort_complex(want), rtol=1e-9)
    assert res.stable


@pytest.mark.parametrize("A,period,match", [
    (lambda t: np.ones(3), 1.0, "square 2-D array"),
    (lambda t: np.ones((2, 3)), 1.0, "square 2-D array"),
    (lambda t: np.full((2, 2), np.nan), 1.0, "not finite"),
    (lambda t: np.eye(2 if t < 0.5 else 3), 1.0, "but A\\(t0\\) was 2x2"),
    (lambda t: np.eye(2), 0.0, "period must be finite and > 0"),
    (lambda t: np.eye(2), float("inf"), "period must be finite and > 0"),
])
def test_bad_input(A, period, match):
    with pytest.raises(InputError, match=match):
        floquet_multipliers(A, period)


def test_solver_failure_is_not_a_verdict():
    with pytest.raises(IntegrationError, match="failed"):
        floquet_multipliers(lambda t: np.array([[1e6]]), 1.0)
