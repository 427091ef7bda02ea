"""The command line's stability lines carry their knee: "with this knee: tier C met"."""
from __future__ import annotations

from kneestab import cli
from kneestab.demo import data_dir


def _run(capsys, *argv):
    status = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def test_compare_prints_the_knee_beside_every_verdict(tmp_path, capsys):
    status, stdout, stderr = _run(capsys, "compare", "--knee", "mcr", "--no-dynamics",
                                  "--samples", 60, "--out", tmp_path / "r", "--quiet")
    assert status == 0, stderr
    lines = stdout.splitlines()
    assert "(with this knee: tier C met)" in lines[0]          # the headline's best variant
    variants = [x for x in lines if x.startswith("  MCR")]
    assert len(variants) == 2
    assert all(x.endswith("1/s; with this knee: tier C met") for x in variants), variants


def test_analyze_prints_the_knee_beside_its_verdict(tmp_path, capsys):
    status, stdout, stderr = _run(capsys, "analyze", data_dir() / "bends.csv", "--knee",
                                  "hinge", "--out", tmp_path / "r")
    assert status == 0, stderr
    line = next(x for x in stdout.splitlines() if "stable and feasible" in x)
    assert "of the trial (with this knee: tier A met, kinematics outside the bands: " in line
