"""The per-sample CSV (issue 12, section 3): it round-trips exactly with its units, NumPy and
pandas read it as it is, and a truncated or corrupt file is refused naming file and line."""
from __future__ import annotations

import numpy as np
import pytest

import kneestab
from kneestab.errors import InputError, TrialError
from kneestab.report import read_samples_csv, write_samples_csv

N = 30


@pytest.fixture(scope="module")
def res(model):
    t, X, V, FG = kneestab.knee_bend(N)
    V = V + 3.0                        # some samples unsolvable: NaN activations, eigenvalues
    return model.evaluate(X, V, FG, t=t)


@pytest.fixture
def extra():
    odd = np.full(N, 0.1)
    odd[:5] = [np.nan, np.inf, -np.inf, -0.0, 5e-324]
    return {"cycle": (np.arange(N) // 10, ""), "odd": (odd, "N s")}


@pytest.fixture
def written(res, extra, tmp_path):
    return write_samples_csv(res, tmp_path / "out" / "samples.csv", extra=extra)


def test_round_trip_is_exact_with_units(res, extra, written):
    assert np.isnan(res.Ee).any()                    # the test covers undefined samples
    back = read_samples_csv(written)
    expected = {**res.as_dict(), **{n: np.asarray(v) for n, (v, _) in extra.items()}}
    assert list(back.columns) == list(expected)
    assert back.units == {**res.units, "cycle": "", "odd": "N s"}
    for name, values in expected.items():
        got = back.columns[name]
        assert got.dtype == values.dtype, name
        np.testing.assert_array_equal(got, values, err_msg=name)   # NaN equal to NaN
    assert np.signbit(back.columns["odd"][3]) and back.columns["odd"][4] == 5e-324


def test_the_format(res, written):
    lines = written.read_text().splitlines()
    assert lines[0].split(",") == res.columns + ["cycle", "odd"]
    assert lines[1].startswith("# units: s,m,m/s,N,")
    assert lines[2].startswith("# kinds: real,")
    assert lines[-1] == f"# end: {N} samples" and len(lines) == N + 4
    row = dict(zip(lines[0].split(","), lines[3].split(",")))
    assert row["stable"] in ("0", "1") and row["case"] in ("1", "2", "3", "4")


def test_numpy_and_pandas_read_it_as_it_is(res, written):
    data = np.genfromtxt(written, delimiter=",", names=True)
    assert data.dtype.names[:4] == ("t", "X", "V", "FG") and data.size == N
    np.testing.assert_array_equal(data["X"], res.X)
    np.testing.assert_array_equal(data["S"], res.S)
    pd = pytest.importorskip("pandas")
    df = pd.read_csv(written, comment="#")
    assert list(df.columns) == res.columns + ["cycle", "odd"] and len(df) == N
    np.testing.assert_array_equal(df["a1"].to_numpy(), res.a1)


def _cut(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("how", ["end line lost", "mid-row", "at a line's end", "rows lost",
                                 "header only"])
def test_a_truncated_file_is_refused_naming_file_and_line(written, how):
    text = written.read_text()
    lines = text.splitlines(keepends=True)
    cut = {"end line lost": "".join(lines[:-1]),
           "mid-row": text[:len(text) - len(lines[-1]) - 7],
           "at a line's end": "".join(lines[:10]),
           "rows lost": "".join(lines[:3] + lines[6:]),
           "header only": lines[0]}[how]
    with pytest.raises(TrialError) as info:
        read_samples_csv(_cut(written, cut))
    assert info.value.file == str(written) and info.value.line is not None
    assert str(written) in str(info.value) and f"line {info.value.line}" in str(info.value)


@pytest.mark.parametrize("old, new, line, column", [
    (",0.1\n", ",0.1x\n", 9, "odd"),             # a bad number (rows 1-5 hold odd values)
    ("# kinds: real", "# kinds: text", 3, "t"),   # an unknown kind
    ("# units: s,", "# units: s,,", 2, None),     # one unit too many
    ("# units:", "# unit:", 2, None),             # not a samples file
])
def test_a_corrupt_file_is_refused(written, old, new, line, column):
    text = written.read_text()
    _cut(written, text.replace(old, new, 1))
    with pytest.raises(TrialError) as info:
        read_samples_csv(written)
    assert (info.value.file, info.value.line, info.value.column) == (str(written), line,
                                                                     column)


def test_a_boolean_must_be_0_or_1(res, tmp_path):
    path = write_samples_csv(res, tmp_path / "s.csv")
    lines = path.read_text().splitlines()
    j = lines[0].split(",").index("stable")
    row = lines[3].split(",")
    row[j] = "2"
    path.write_text("\n".join(lines[:3] + [",".join(row)] + lines[4:]) + "\n")
    with pytest.raises(TrialError, match="'2' is not 0 or 1") as info:
        read_samples_csv(path)
    assert (info.value.line, info.value.column) == (4, "stable")


def test_a_missing_file(tmp_path):
    with pytest.raises(TrialError, match="no such file"):
        read_samples_csv(tmp_path / "none.csv")


@pytest.mark.parametrize("extra, match", [
    ({"X": (np.zeros(N), "m")}, "already a column"),
    ({"bad name": (np.zeros(N), "")}, "identifier"),
    ({"short": (np.zeros(N - 1), "")}, "one per sample"),
    ({"text": (np.array(["a"] * N), "")}, "numbers or booleans"),
    ({"c": (np.zeros(N), "m,s")}, "comma"),
])
def test_bad_extra_columns(res, tmp_path, extra, match):
    with pytest.raises(InputError, match=match):
        write_samples_csv(res, tmp_path / "s.csv", extra=extra)
    assert not (tmp_path / "s.csv").exists()
