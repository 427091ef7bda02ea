"""The command line on a lab's own files: every reading option of analyze, the output folder,
compare on one's own subject and trial, the per-sample CSV, the real C3D files.

In-process (``cli.main``) for speed; the one-line error contract is the same as in a
subprocess (tests/cli/test_cli.py checks that).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from kneestab import cli
from kneestab.data import read_params, read_trial
from kneestab.demo import data_dir
from kneestab.report.samples import read_samples_csv
from kneestab.studies.compare import compare, trial_cycle
from tests.data.test_lab_files import MASS, _two_plate_c3d
from tests.lab_files import LAB_FILES, needs_lab_files

DEMO = data_dir()


def _run(capsys, *argv):
    status = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return status, out.out, out.err


def test_analyze_with_every_reading_option(tmp_path, capsys):
    out = tmp_path / "r"
    status, stdout, stderr = _run(
        capsys, "analyze", DEMO / "bends.c3d", "--knee", "mcr", "--flexor", "bi",
        "--mass", 75, "--start", 0.2, "--end", 3.2, "--force", 1, "--force-sign", "auto",
        "--hip", "HIP", "--ankle", "ANKLE", "--vertical", "z", "--horizontal", "x",
        "--emg", "vl=EMG_vastus_lateralis", "--emg", "bf=EMG_biceps_femoris",
        "--emg-group", "vl=extensor", "--emg-group", "bf=flexor", "--max-gap", 5,
        "--cutoff-markers", 6, "--cutoff-force", 20, "--out", out)
    assert status == 0, stderr
    # the agreement in its one wording; the groups as given
    assert "  EMG vl (extensor): r = " in stdout and "  EMG bf (flexor): r = " in stdout
    line = next(x for x in stdout.splitlines() if "EMG vl" in x)
    assert " at 0 ms, " in line and line.endswith(" ms")
    # warnings are 'warning: ...' lines on stderr, never indented or on stdout
    assert "warning:" not in stdout
    assert any(x.startswith("warning: EMG vl: no MVC recording") for x in stderr.splitlines())
    data = json.loads((out / "analysis.json").read_text())
    read_as = data["inputs"]["read_as"]
    assert read_as["mass"] == "mass=" and read_as["plane"] == "xz"
    assert read_as["force"] == "force platform 1, z component"
    assert read_as["emg"] == "vl=EMG_vastus_lateralis, bf=EMG_biceps_femoris"
    assert data["inputs"]["duration_s"] == pytest.approx(3.0, abs=1e-9)
    assert {a["muscle"]: a["group"] for a in data["emg"]["agreement"]} == {"vl": "extensor",
                                                                          "bf": "flexor"}
    # the per-sample CSV: every column with its unit, the numbers of the JSON summary
    samples = read_samples_csv(out / "samples.csv")
    assert samples.units["X"] == "m" and samples.units["eig1_re"] == "1/s"
    assert samples.units["FG"] == "N" and samples.units["cycle"] == ""
    for name in ("X", "V", "FG", "Ge", "Gf", "Ee", "Ef", "S", "B", "a1", "a2", "eig1_re",
                 "eig2_im", "case", "feasible", "stable", "cycle"):
        assert name in samples.columns
    ok = samples.columns["stable"] & samples.columns["feasible"]
    assert ok.mean() == pytest.approx(data["stability"]["fraction_stable_and_feasible"])
    assert samples.columns["cycle"].max() == data["cycles"]["count"]


def test_out_is_checked_first_and_stale_files_refused(tmp_path, capsys):
    out = tmp_path / "r"
    args = ("analyze", DEMO / "bends.csv", "--out", out)
    assert _run(capsys, *args)[0] == 0
    written = sorted(p.name for p in out.iterdir())
    mine = out / "notes.txt"
    mine.write_text("the user's own file")
    first = (out / "analysis.json").stat().st_mtime_ns
    status, _, stderr = _run(capsys, *args)
    assert status == 2 and stderr.startswith(
        f"kneestab: error: --out {out}: holds {len(written)} file(s) of an earlier run "
        f"({', '.join(written[:6])}")
    assert "notes.txt" not in stderr
    assert "--overwrite" in stderr and (out / "analysis.json").stat().st_mtime_ns == first
    (out / "emg.png").unlink()              # a file of the earlier run may be missing
    assert _run(capsys, *args, "--overwrite")[0] == 0
    assert mine.read_text() == "the user's own file"       # only kneestab's files replaced
    assert (out / "analysis.json").stat().st_mtime_ns != first
    # a file in the way, before any work
    blocked = tmp_path / "file"
    blocked.write_text("")
    status, _, stderr = _run(capsys, "analyze", DEMO / "bends.csv", "--out", blocked)
    assert status == 2 and "is a file, not a folder" in stderr and "analysing" not in stderr


@pytest.mark.parametrize("argv,message", [
    (("--hip", "HIP"), r"--hip apply to C3D files only; .*bends\.csv is read as CSV"),
    (("--emg", "vl"), None),
    (("--emg-group", "vastus_lateralis"), r"--emg-group 'vastus_lateralis': use --emg-group "
     r"MUSCLE=GROUP"),
    (("--start", "5", "--end", "1"), r"start \(5 s\) must come before end \(1 s\)"),
    (("--mass", "-3"), r"body mass \(mass=\) must be > 0 kg"),
])
def test_bad_options_are_one_line_errors(argv, message, capsys):
    path = DEMO / ("bends.c3d" if argv[0] == "--emg" else "bends.csv")
    status, _, stderr = _run(capsys, "analyze", path, *argv, "--out", "/nonexistent/never")
    assert status == 2 and stderr.startswith("kneestab: error:") and stderr.count("\n") == 1
    if message:
        import re
        assert re.search(message, stderr), stderr


def test_analyze_a_two_plate_file_summed(tmp_path, capsys):
    path = tmp_path / "two.c3d"
    _two_plate_c3d(path, up="y", n=500)
    status, stdout, stderr = _run(capsys, "analyze", path, "--out", tmp_path / "r")
    assert status == 0, stderr
    data = json.loads((tmp_path / "r" / "analysis.json").read_text())
    assert data["inputs"]["read_as"]["force"] == "force platforms 1+2, y component"
    assert data["inputs"]["mass_kg"] == MASS
    assert data["force_consistency"]["weight_ratio"] == pytest.approx(1.0, abs=0.02)
    status, _, stderr = _run(capsys, "analyze", path, "--vertical", "z", "--out",
                             tmp_path / "s")
    assert status == 2 and "gravity points along y" in stderr and "--vertical y" in stderr


def test_compare_on_ones_own_subject_and_trial_matches_the_api(tmp_path, capsys):
    out = tmp_path / "c"
    status, stdout, stderr = _run(capsys, "compare", "--params", DEMO / "subject.toml",
                                  "--trial", DEMO / "bends.c3d", "--no-dynamics",
                                  "--out", out)
    assert status == 0, stderr
    assert "compare: bends: cycle 2 of 3 (the cycle of median duration)" in stderr
    data = json.loads((out / "compare.json").read_text())
    params, _ = read_params(DEMO / "subject.toml")
    cycle = trial_cycle(read_trial(DEMO / "bends.c3d"))
    api = compare(cycle.t, cycle.X, cycle.V, cycle.FG, dynamics=False,
                  params={k: v for k, v in params.items() if k != "activation_rate"})
    assert data["headline"] == api.headline()
    for v in api.variants:
        mine = data["variants"][f"{v.knee}_{v.flexor}"]
        assert mine["fraction_stable_and_feasible"] == v.summary()[
            "fraction_stable_and_feasible"]
        assert mine["whole_cycle_stable_and_feasible"] == v.whole_cycle
        table = read_samples_csv(out / f"samples_{v.knee}_{v.flexor}.csv").columns
        np.testing.assert_array_equal(table["Ee"], v.result.Ee)
        np.testing.assert_array_equal(table["stable"], v.result.stable)


def test_compare_restricted_to_one_knee(tmp_path, capsys):
    status, stdout, stderr = _run(capsys, "compare", "--knee", "mcr", "--params",
                                  DEMO / "subject.toml", "--samples", 60, "--no-dynamics",
                                  "--out", tmp_path / "c")
    assert status == 0, stderr
    assert "note:" in stderr and "ko, ku, r" in stderr          # the hinge's, not used
    assert stdout.startswith("Of the variants compared (MCR mono, MCR bi)")
    names = {p.name for p in (tmp_path / "c").iterdir()}
    assert "samples_hinge_mono.csv" not in names and "samples_mcr_bi_geometric.csv" in names


@pytest.mark.parametrize("text,message", [
    ("t,X,V\n0,0.7,0\n", r"lacks the column\(s\) FG; give a CSV with the header line "
     r"t,X,V,FG \(s, m, m/s, N\) \(its header: t, X, V\)"),
    ("t,X,V,FG\n0,0.7,0,700\n0.1,0.7\n", r"is not a CSV with the header line t,X,V,FG"),
    ("t,X,V,FG\n0,0.7,0,700\n0.1,abc,0,700\n0.2,0.7,0,700\n",
     r"column X \(m\) is not a finite number in data row 2"),
    ("\x00\x01binary", r"--trajectory"),
])
def test_a_wrong_trajectory_file_is_one_line(tmp_path, capsys, text, message):
    path = tmp_path / "traj.csv"
    path.write_text(text)
    status, _, stderr = _run(capsys, "compare", "--trajectory", path, "--no-dynamics",
                             "--out", tmp_path / "c")
    assert status == 2 and stderr.count("\n") == 1, stderr
    import re
    assert re.search(message, stderr), stderr


def test_version_and_demo_data_dir(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    import kneestab
    assert info.value.code == 0 and capsys.readouterr().out == f"kneestab {kneestab.__version__}\n"
    status, stdout, _ = _run(capsys, "demo", "--data-dir")
    assert status == 0 and Path(stdout.strip()) == DEMO and (DEMO / "bends.c3d").is_file()


def test_help_shows_the_defaults(capsys):
    with pytest.raises(SystemExit):
        cli.main(["analyze", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: out/analyze)" in text and "(default: 6.0)" in text
    assert "(default: auto)" in text and "(default: None)" not in text


# --- the real files ----------------------------------------------------------------------------


@needs_lab_files
@pytest.mark.parametrize("name,argv,message", [
    ("BTS.c3d", (), "no hip marker found by the default labels"),
    ("BTS.c3d", ("--hip", "r asis", "--ankle", "r heel", "--mass", 70),
     "marker data missing (NaN) for 278 frames"),
    ("FP_Type1.c3d", ("--hip", "r asis", "--ankle", "r mall", "--mass", 70, "--vertical", "z"),
     "gravity points along y"),
    ("Vicon.c3d", ("--hip", "ASISr", "--ankle", "STYLu", "--mass", 70),
     "has no force platform and no analog channel"),
    ("Optotrak.c3d", ("--hip", "Marker_1", "--ankle", "Marker_2", "--mass", 70),
     "has 29 of 1149 frames"),
])
def test_real_files_from_the_command_line(tmp_path, capsys, name, argv, message):
    status, _, stderr = _run(capsys, "analyze", LAB_FILES / name, *argv, "--out", tmp_path)
    assert status == 2 and stderr.count("\n") == 1 and "Traceback" not in stderr
    assert stderr.startswith(f"kneestab: error: {LAB_FILES / name}") and message in stderr


@needs_lab_files
def test_qualisys_is_analysed_with_its_unnamed_emg_left_out(tmp_path, capsys):
    status, stdout, stderr = _run(capsys, "analyze", LAB_FILES / "Qualisys.c3d", "--hip",
                                  "R_FTC", "--ankle", "R_FAL", "--mass", 50, "--emg-group",
                                  "3=extensor", "--out", tmp_path)
    assert status == 0, stderr
    lines = stderr.splitlines()
    assert ("warning: EMG 1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16: the names say "
            "neither extensor nor flexor; left out (give the group: groups={'1': 'extensor'}, "
            "--emg-group 1=extensor)") in lines
    assert "  EMG 3 (extensor): r = " in stdout


def test_fit_demo_and_simulate_check_their_out_first(tmp_path, capsys):
    sim = tmp_path / "p.csv"
    args = ("simulate-legpress", "--load", 25, "--out", sim)
    assert _run(capsys, *args)[0] == 0
    status, _, stderr = _run(capsys, *args)
    assert status == 2 and f"--out {sim}: exists; give --overwrite" in stderr
    assert _run(capsys, *args, "--overwrite")[0] == 0
    fit_out = tmp_path / "fit"
    fit_out.mkdir()
    (fit_out / "fit.json").write_text("{}")               # an earlier run's
    status, _, stderr = _run(capsys, "fit", sim, "--out", fit_out)
    assert status == 2 and "holds 1 file(s) of an earlier run (fit.json)" in stderr
    assert "fitting" not in stderr                          # before any work
    demo_out = tmp_path / "demo"
    (demo_out / "compare").mkdir(parents=True)
    (demo_out / "compare" / "compare.md").write_text("")
    status, stdout, stderr = _run(capsys, "demo", "--out", demo_out)
    assert status == 2 and "compare: holds 1 file(s)" in stderr and stdout == ""
