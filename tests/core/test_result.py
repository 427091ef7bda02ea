"""Result's columns and units (issue 12, section 3): every column has its unit, the outputs'
from the generated metadata; ``to_dataframe`` with pandas, a one-line fix without it."""
from __future__ import annotations

import sys

import numpy as np
import pytest

import kneestab
from kneestab.core import INPUT_UNITS
from kneestab.errors import InputError


@pytest.fixture(scope="module")
def res(model):
    t, X, V, FG = kneestab.knee_bend(40)
    return model.evaluate(X, V, FG, t=t)


def test_every_column_has_its_unit(res):
    fields = res.model.metadata["sample"]["fields"]
    assert list(res.units) == res.columns == list(res.as_dict())
    assert res.columns[:4] == ["t", "X", "V", "FG"]
    assert res.columns[-4:] == ["eig1_re", "eig1_im", "eig2_re", "eig2_im"]
    for name, unit in res.units.items():
        assert unit == (INPUT_UNITS[name] if name in INPUT_UNITS else fields[name]["unit"])
    assert {n: res.units[n] for n in ("t", "X", "V", "FG", "S", "a2", "eig1_re", "stable")} \
        == {"t": "s", "X": "m", "V": "m/s", "FG": "N", "S": "N/m", "a2": "1/s^2",
            "eig1_re": "1/s", "stable": ""}


def test_columns_without_time(model):
    t, X, V, FG = kneestab.knee_bend(8)
    r = model.evaluate(X, V, FG)
    assert r.columns[:3] == ["X", "V", "FG"] and "t" not in r.units


def test_eigenvalue_columns_are_the_eigenvalues(res):
    table = res.as_dict()
    for k in (0, 1):
        assert np.array_equal(table[f"eig{k + 1}_re"], res.eig[:, k].real)
        assert np.array_equal(table[f"eig{k + 1}_im"], res.eig[:, k].imag)


def test_to_dataframe(res):
    pd = pytest.importorskip("pandas")
    df = res.to_dataframe()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == res.columns
    assert len(df) == len(res) and df.attrs["units"] == res.units
    for name, values in res.as_dict().items():
        assert df[name].dtype == values.dtype
        np.testing.assert_array_equal(df[name].to_numpy(), values)
    df.loc[0, "X"] = -1.0               # a copy: the result is untouched
    assert res.X[0] != -1.0


def test_to_dataframe_without_pandas_says_how_to_install(res, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)     # import pandas -> ImportError
    with pytest.raises(InputError, match=r"pip install kneestab\[pandas\]"):
        res.to_dataframe()


def test_a_result_pickles_and_keeps_its_fields():
    """compare's worker processes send Results back: a pickled Result is the same Result
    (its field lookup must not recurse on the half-built copy)."""
    import pickle
    model = kneestab.Model("mcr", "bi")
    res = model.evaluate(*kneestab.knee_bend(40)[1:])
    back = pickle.loads(pickle.dumps(res))
    np.testing.assert_array_equal(back.Ee, res.Ee)
    np.testing.assert_array_equal(back.eig, res.eig)
    assert back.stable.dtype == bool and back.model.variant == "mcr_bi"
    with pytest.raises(AttributeError, match="no field 'nope'; fields: knee_coordinate"):
        _ = back.nope
