"""Parameter files: TOML and JSON round trips and every malformed case (issue 5, §4)."""
from __future__ import annotations

import pytest

import kneestab
from kneestab import ParameterError
from kneestab.data.paramfile import read_params, write_params
from kneestab.errors import ParameterFileWarning


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_and_model_use(tmp_path, suffix):
    params = {"fiso_e": 17000.0, "vmax_e": 0.75, "pmax_e": 1700.0}
    path = write_params(tmp_path / f"p{suffix}", params, knee="mcr", flexor="bi",
                        provenance={"source": "test", "trials": 2})
    got, model = read_params(path)
    assert got == params and model == {"knee": "mcr", "flexor": "bi"}
    m = kneestab.Model(**model, **got)
    assert m.params["fiso_e"] == 17000.0


def test_flat_file_is_accepted(tmp_path):
    path = tmp_path / "flat.toml"
    path.write_text("m = 70\nfiso_e = 2e4\n")
    assert read_params(path) == ({"m": 70.0, "fiso_e": 20000.0}, {})


@pytest.mark.parametrize("text,match", [
    ("fiso = 1\n", "unknown parameter 'fiso'"),
    ("FISO_E = 1\n", "did you mean 'fiso_e'"),
    ('m = "heavy"\n', "m must be a finite number"),
    ("m = nan\n", "m must be a finite number"),
    ("m = true\n", "m must be a finite number"),
    ("m = \n", "not valid TOML"),
    ("[parameters]\nm = 1\n[other]\nx = 1\n", "unknown section"),
    ('[model]\nknee = "mcr"\nspeed = 1\n', "accepts knee and flexor"),
])
def test_malformed_files_name_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError, match=match):
        read_params(path)


def test_bad_json_missing_file_and_suffix(tmp_path):
    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(ParameterError, match="not valid JSON"):
        read_params(tmp_path / "a.json")
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        read_params(tmp_path / "missing.toml")
    (tmp_path / "p.yaml").write_text("m: 1")
    with pytest.raises(ParameterError, match="use a .toml or .json"):
        read_params(tmp_path / "p.yaml")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(ParameterError, match="mapping"):
        read_params(tmp_path / "list.json")


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_a_fit_that_did_not_converge_warns_naming_the_file(tmp_path, suffix):
    """Issue 12: analyze --params must say when the file comes from an unconverged fit."""
    path = write_params(tmp_path / f"p{suffix}", {"fiso_e": 17000.0},
                        provenance={"source": "kneestab fit", "converged": False, "held": []})
    with pytest.warns(ParameterFileWarning, match=f"{path}.*did not converge"):
        assert read_params(path)[0] == {"fiso_e": 17000.0}


def test_held_parameters_warn_and_converged_fits_do_not(tmp_path):
    held = write_params(tmp_path / "held.toml", {"fiso_e": 17000.0, "vmax_e": 0.8},
                        provenance={"converged": True, "held": ["vmax_e", "pmax_e"]},
                        comment="vmax_e, pmax_e: not estimated")
    assert held.read_text().startswith("# kneestab parameters\n# vmax_e, pmax_e: not estimated\n")
    with pytest.warns(ParameterFileWarning, match="vmax_e, pmax_e were not estimated"):
        read_params(held)
    # filterwarnings=error: a converged fit with nothing held reads without a warning
    fine = write_params(tmp_path / "fine.toml", {"fiso_e": 17000.0},
                        provenance={"converged": True, "held": []})
    assert read_params(fine)[0] == {"fiso_e": 17000.0}


def test_provenance_must_be_a_table(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"parameters": {"m": 70}, "provenance": 3}')
    with pytest.raises(ParameterError, match=r"\[provenance\] must be a table"):
        read_params(path)


def test_toml_carries_units_as_comments_and_reads_back(tmp_path):
    """Issue 13 §2: every value of [parameters] and [legpress], and each ci_ interval of
    [provenance], has its unit as a comment; tomllib ignores them (the round trip holds)."""
    import tomllib
    params = {"fiso_e": 3000.0, "vmax_e": 0.75, "m": 70.0, "flexion_opt_e": 1.0,
              "fecc_e": 1.5}
    path = write_params(tmp_path / "p.toml", params, legpress={"activation_rate": 7.0},
                        provenance={"source": "test", "ci_fiso_e": [2900.0, 3100.0],
                                    "held": []}, comment="a comment")
    text = path.read_text()
    for line in ("fiso_e = 3000.0  # N", "vmax_e = 0.75  # m/s", "m = 70.0  # kg",
                 "flexion_opt_e = 1.0  # rad", "fecc_e = 1.5  # 1",
                 "activation_rate = 7.0  # 1/s", "ci_fiso_e = [  # N"):
        assert line in text.splitlines(), line
    assert 'source = "test"\n' in text                    # no unit where there is none
    got, _ = read_params(path)
    assert got == {**params, "activation_rate": 7.0}
    assert tomllib.loads(text)["provenance"]["ci_fiso_e"] == [2900.0, 3100.0]
