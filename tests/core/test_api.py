"""The public API (issue §3): names users and later issues rely on."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import kneestab


def test_params_are_read_only_defaults(model):
    p = model.params
    assert p["m"] == 75.0 and p["lo"] == 0.43 and p["fiso_e"] == 18000.0
    assert p["r"] == pytest.approx(0.37 / (2 * np.pi))
    with pytest.raises(TypeError):
        p["m"] = 80.0
    info = model.parameter_info["fiso_e"]
    assert info.unit == "N" and "KneeExt" in info.source


def test_with_params_returns_new_model(model):
    m2 = model.with_params(lo=0.45, fiso_e=20000.0)
    assert m2.params["lo"] == 0.45 and m2.params["fiso_e"] == 20000.0
    assert model.params["lo"] == 0.43
    assert m2.valid_range[1] == pytest.approx(0.88)
    t, X, V, FG = kneestab.knee_bend(40)
    a, b = model.evaluate(X, V, FG), m2.evaluate(X, V, FG)
    assert not np.allclose(a.Ge, b.Ge)
    assert "lo=0.45" in repr(m2)


def test_result_fields_and_types(model):
    t, X, V, FG = kneestab.knee_bend(64)
    res = model.evaluate(X, V, FG, t=t)
    n = 64
    for name in ("Ge", "Gf", "fme", "fmf", "S", "B", "a1", "a2", "Ee", "Ef"):
        assert getattr(res, name).shape == (n,) and getattr(res, name).dtype == np.float64
    assert res.eig.shape == (n, 2) and res.eig.dtype == np.complex128
    assert res.case.dtype.kind == "i" and set(np.unique(res.case)) <= {1, 2, 3, 4}
    assert res.feasible.dtype == bool and res.stable.dtype == bool
    assert res.t is t or np.array_equal(res.t, t)
    table = res.as_dict()
    assert list(table)[:4] == ["t", "X", "V", "FG"]
    assert all(len(v) == n for v in table.values())
    with pytest.raises(AttributeError, match="no field 'Gx'"):
        _ = res.Gx
    s = res.summary()
    assert 0 <= s["fraction_stable"] <= 1 and s["samples"] == n


def test_prescribed_activations_are_used(model):
    t, X, V, FG = kneestab.knee_bend(32)
    Ee, Ef = np.full(32, 0.3), np.full(32, 0.05)
    res = model.evaluate(X, V, FG, Ee=Ee, Ef=Ef)
    assert res.prescribed and np.array_equal(res.Ee, Ee) and np.array_equal(res.Ef, Ef)
    np.testing.assert_allclose(res.FG_model, res.Ge * 0.3 * res.fme - res.Gf * 0.05 * res.fmf,
                               rtol=1e-14)
    assert res.feasible.all()


def test_lists_and_scalars_like_sequences_are_accepted(model):
    res = model.evaluate([0.7], [0.0], [735.75])
    assert len(res) == 1


def test_cli_reports_errors_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "kneestab", "compare", "--out", str(tmp_path),
                          "--samples", "0"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and out.stderr.startswith("kneestab: error:")


def test_readme_parameter_table_is_current():
    """The README's table is `python -m kneestab params`: defaults, units, sources documented."""
    from pathlib import Path

    from kneestab.report import parameter_table
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert parameter_table() in readme


def test_the_public_api_keeps_its_names():
    """Version 0.2 moved the modules, not the names of ``import kneestab``."""
    names = {"Model", "Result", "latex", "latex_names", "knee_bend", "KNEES", "FLEXORS",
             "floquet_multipliers", "FloquetResult", "IntegrationError", "cycle_floquet",
             "NoCycleError", "Perturbation", "perturbation_response", "activation_region",
             "KneestabError", "InputError", "ParameterError", "RangeError", "KernelError",
             "ArtefactError", "BackendWarning"}
    assert names <= set(kneestab.__all__)
    for name in kneestab.__all__:
        assert getattr(kneestab, name) is not None
    assert kneestab.__version__ == "0.2.0"
