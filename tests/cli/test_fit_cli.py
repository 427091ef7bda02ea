"""kneestab fit on what users give it (issue 12 §2): isometric trials alone, a load in N, a
file that is not a leg press, and a parameter file from a fit that did not converge."""
from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import pytest

from kneestab import cli
from kneestab.data import read_params, write_csv
from kneestab.demo import data_dir
from kneestab.errors import ParameterFileWarning
from kneestab.legpress import simulate_legpress


def _fit(*args) -> int:
    """``kneestab fit ARGS`` in this process, its warnings shown as on the console (the
    ``warning: ...`` lines of stderr), not raised by filterwarnings=error."""
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        return cli.main(["fit", *args])


def _csv(tmp_path, name, *args, **kwargs):
    trial = simulate_legpress({}, *args, seed=1, name=name, **kwargs)
    return str(write_csv(trial, tmp_path / f"{name}.csv", skip_arrays=True))


def test_isometric_trials_alone_write_the_report_with_held_parameters(tmp_path, capsys):
    files = [_csv(tmp_path, f"iso{i}", 85.0, math.pi / 2, X0, 1.0, 500.0, kind="isometric",
                  noise=(5.0, 0.0)) for i, X0 in enumerate((0.6, 0.7))]
    out = tmp_path / "fit"
    assert _fit(*files, "--out", str(out)) == 0
    for name in ("parameters.toml", "fit.md", "fit.json", "fit.png"):
        assert (out / name).stat().st_size > 0, name
    data = tomllib.loads((out / "parameters.toml").read_text())
    assert data["provenance"]["held"] == ["vmax_e", "pmax_e"]
    printed = capsys.readouterr()
    assert "HELD" in (out / "fit.md").read_text() and "HELD" in printed.out
    assert "warning: leg-press fit: not identifiable from these trials: vmax_e, pmax_e" \
        in printed.err
    # the file says so again where it is used
    with pytest.warns(ParameterFileWarning, match="vmax_e, pmax_e were not estimated"):
        read_params(out / "parameters.toml")


def test_a_load_in_newton_is_refused_with_the_hint(tmp_path, capsys):
    path = tmp_path / "press_834.csv"
    good = _csv(tmp_path, "press", 85.0, math.pi / 2, 0.6, 1.5, 500.0, noise=(3.0, 1e-4))
    text = Path(good).read_text()
    assert "# load_mass: 85.0\n" in text
    path.write_text(text.replace("# load_mass: 85.0\n", "# load_mass: 834\n"))
    assert _fit(str(path), "--out", str(tmp_path / "fit")) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("kneestab: error: trial 0 ('press', ") and str(path) in err
    assert "is load_mass in N? give kg (834 N = 85 kg)" in err
    assert not (tmp_path / "fit").exists()


@pytest.mark.parametrize("name", ["bends.csv", "bends.c3d"])
def test_a_knee_bend_file_is_refused_in_one_line_naming_it(name, tmp_path, capsys):
    path = data_dir() / name
    assert _fit(str(path), "--out", str(tmp_path / "fit")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"kneestab: error: {path}: is a knee-bend trial")


def test_a_fit_that_did_not_converge_is_recorded_and_warned_of(tmp_path, capsys):
    files = [_csv(tmp_path, f"press{m:g}", m, math.pi / 4, 0.6, 1.5, 500.0, noise=(3.0, 1e-4))
             for m in (25.0, 85.0)]
    out = tmp_path / "fit"
    assert _fit(*files, "--max-iterations", "1", "--out", str(out)) == 3
    assert "warning: leg-press fit did not converge" in capsys.readouterr().err
    text = (out / "parameters.toml").read_text()
    assert "# the fit did NOT converge" in text
    assert tomllib.loads(text)["provenance"]["converged"] is False
    with pytest.warns(ParameterFileWarning,
                      match=f"{out / 'parameters.toml'} comes from a fit that did not converge"):
        read_params(out / "parameters.toml")
