"""The shipped demo subject and the command line end to end on it (issue 5, §4-5)."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from kneestab import demo
from kneestab.data import read_trial
from kneestab.demo.subject import LEG_PRESS, make_subject

SUBCOMMANDS = ["build", "params", "demo", "compare", "analyze", "fit", "simulate-legpress",
               "derive"]


def _run(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "kneestab", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_shipped_files_are_what_the_script_makes(tmp_path):
    """``python -m kneestab.demo`` regenerates the shipped subject exactly (fixed seeds)."""
    made = make_subject(tmp_path)
    for path in made.values():
        shipped = demo.data_dir() / path.name
        if path.suffix == ".c3d":  # compare the content read back
            a, b = read_trial(path), read_trial(shipped)
            np.testing.assert_array_equal(a.X, b.X)
            force = "FG" if hasattr(a, "FG") else "F"
            np.testing.assert_array_equal(getattr(a, force), getattr(b, force))
            assert set(getattr(a, "emg", {})) == set(getattr(b, "emg", {}))
        else:
            assert path.read_bytes() == shipped.read_bytes(), path.name


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_every_subcommand_has_help(command):
    out = _run(command, "--help", timeout=120)
    assert out.returncode == 0 and f"usage: kneestab {command}" in out.stdout


def test_fit_then_analyze_on_the_demo_data(tmp_path):
    data = demo.data_dir()
    fit = _run("fit", *(str(data / f"{n}.csv") for n, *_ in LEG_PRESS),
               "--params", str(data / "subject.toml"), "--out", str(tmp_path / "fit"))
    assert fit.returncode == 0, fit.stderr
    fitted = json.loads((tmp_path / "fit" / "fit.json").read_text())
    assert fitted["converged"] and set(fitted["params"]) == {"fiso_e", "vmax_e", "pmax_e",
                                                             "activation_rate"}
    # the synthetic subject has the default muscles: recovered within the intervals
    for name, truth in (("fiso_e", 18000.0), ("vmax_e", 0.8), ("pmax_e", 1825.0)):
        lo, hi = fitted["ci"][name]
        assert lo <= truth <= hi
    params = tmp_path / "fit" / "parameters.toml"
    assert "activation_rate" in params.read_text()
    args = ["analyze", str(data / "bends.c3d"), "--knee", "mcr", "--flexor", "bi",
            "--params", str(params), "--out", str(tmp_path / "analyze")]
    for muscle in ("vastus_lateralis", "biceps_femoris"):
        args += ["--mvc", f"{muscle}={data / f'mvc_{muscle}.csv'}"]
    an = _run(*args)
    assert an.returncode == 0, an.stderr
    assert "not used by knee=mcr" in an.stderr      # the hinge geometry of the leg press
    report = json.loads((tmp_path / "analyze" / "analysis.json").read_text())
    assert report["model"]["parameters"]["fiso_e"] == pytest.approx(fitted["params"]["fiso_e"])
    assert report["cycles"]["count"] >= 3
    assert [a["group"] for a in report["emg"]["agreement"]] == ["extensor", "flexor"]
    for name in ("analysis.md", "trajectory.png", "force_consistency.png", "emg.png"):
        assert (tmp_path / "analyze" / name).stat().st_size > 0


def test_simulate_legpress_command(tmp_path):
    out = _run("simulate-legpress", "--load", "25", "--noise-force", "3", "--out",
               str(tmp_path / "p.csv"))
    assert out.returncode == 0, out.stderr
    trial = read_trial(tmp_path / "p.csv")
    assert trial.kind == "concentric" and trial.load_mass == 25.0
    bad = _run("simulate-legpress", "--load", "5000", "--out", str(tmp_path / "q.csv"))
    assert bad.returncode == 2 and "kneestab: error:" in bad.stderr
    assert not (tmp_path / "q.csv").exists()


@pytest.mark.slow
def test_demo_runs_the_whole_method(tmp_path):
    out = _run("demo", "--out", str(tmp_path), "--samples", "120")
    assert out.returncode == 0, out.stderr
    for step in ("1/3 fit", "2/3 analyze", "3/3 compare"):
        assert step in out.stdout
    for name in ("fit/parameters.toml", "fit/fit.png", "analyze/analysis.json",
                 "compare/compare.md", "compare/floquet_multipliers.png"):
        assert (tmp_path / name).exists()
    # the optimal co-activation of the comparison (tests/studies/test_compare.py has the rest):
    # an effort for every converged solution, a reason for every one that is not valid
    compared = json.loads((tmp_path / "compare" / "compare.json").read_text())
    assert "### Optimal co-activation" in (tmp_path / "compare" / "compare.md").read_text()
    for v in compared["variants"].values():
        rows = v["cycle"]["effort_comparison"]
        assert set(rows) == {"paper_minimum", "frozen_time", "floquet"}
        for row in rows.values():
            assert (row["effort"] is not None) == bool(row["converged"])
            assert row["valid"] or row["reason"]
            assert not row["valid"] or row["effort"] is not None
    assert not list(tmp_path.rglob(".*.tmp")), "temporary files left behind"
