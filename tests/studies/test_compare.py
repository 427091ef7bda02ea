"""The four-variant comparison (research questions a-c) end to end."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import kneestab
from kneestab import InputError, ParameterError
from kneestab.core import activation_region
from kneestab.report.compare import markdown, write_report
from kneestab.studies.compare import PAPER_VARIANTS, compare


@pytest.fixture(scope="module")
def comparison():
    """Everything but the optimal co-activation, which the demo's test checks on the demo's
    comparison (the same four variants at the same 120 samples: computing it twice cost
    about 2.5 minutes of the suite). The variants are studied in two worker processes, as
    ``kneestab compare`` does; ``test_workers_give_the_serial_result`` checks that against
    one process."""
    return compare(samples=120, coactivation=(0.0, 0.1), optimum=False, workers=2)


def test_workers_give_the_serial_result(comparison):
    """A variant studied in this process (one variant: no workers) has the same summary,
    number for number, as the same variant studied in a worker."""
    alone = compare(samples=120, coactivation=(0.0, 0.1), optimum=False, knee="hinge",
                    flexor="bi", workers=2)
    mine = json.dumps(alone.to_dict()["variants"]["hinge_bi"], sort_keys=True)
    theirs = json.dumps(comparison.to_dict()["variants"]["hinge_bi"], sort_keys=True)
    assert mine == theirs
    assert comparison.variants[1].cycle.floquet is not None    # the worker did the dynamics
    with pytest.raises(InputError, match="workers"):
        compare(samples=20, dynamics=False, workers=0)


def test_all_four_variants_and_the_headline(comparison):
    d = comparison.to_dict()
    assert list(d["variants"]) == [f"{k}_{f}" for k, f in PAPER_VARIANTS]
    h = d["headline"]
    whole = {v["label"] for v in d["variants"].values() if v["whole_cycle_stable_and_feasible"]}
    assert set(h["whole_cycle_stable"]) == whole
    assert h["reproduced"] == (whole == {"MCR bi"})
    assert ("Reproduced" if h["reproduced"] else "Not reproduced") in h["statement"]


def test_summaries_agree_with_direct_evaluation(comparison):
    t, X, V, FG = kneestab.knee_bend(120)
    for key in PAPER_VARIANTS:
        res = kneestab.Model(*key).evaluate(X, V, FG)
        got = comparison.to_dict()["variants"]["_".join(key)]
        assert got["fraction_stable_and_feasible"] == pytest.approx(
            (res.stable & res.feasible).mean())
        assert got["fraction_both_eigenvalues_negative"] == pytest.approx(
            (res.eig.real < 0).all(axis=1).mean())
        # every sample that is not stable and feasible has exactly one reason
        total = sum(w["fraction_of_cycle"] for w in got["why_not"].values())
        assert total == pytest.approx(1 - got["fraction_stable_and_feasible"])


def test_coactivation_reproduces_FG_and_zero_level_is_minimal(comparison):
    for v in comparison.variants:
        zero = v.coactivation["0"]
        assert zero["fraction_stable_and_feasible"] == pytest.approx(v.ok.mean(), abs=0.02)
        r = v.result
        Ef = r.Ef + 0.1
        Ee = (r.FG + r.Gf * r.fmf * Ef) / (r.Ge * r.fme)
        again = v.model.evaluate(r.X, r.V, r.FG, Ee=Ee, Ef=Ef)
        np.testing.assert_allclose(again.FG_model, r.FG, rtol=1e-9)


def test_biarticular_check_reports_small_length_change(comparison):
    for v in comparison.to_dict()["biarticular_approximation_check"].values():
        assert 0 < v["flexor_length_change_m"] < 0.01


def test_report_files(comparison, tmp_path):
    paths = write_report(comparison, tmp_path)
    data = json.loads(paths["json"].read_text())           # strict JSON: no NaN
    assert set(data["variants"]) == {f"{k}_{f}" for k, f in PAPER_VARIANTS}
    md = paths["markdown"].read_text()
    for label in ("HJ mono", "HJ bi", "MCR mono", "MCR bi"):
        assert f"| {label} |" in md
    for name in ("eigenvalues", "activations", "geometric_functions", "fourbar"):
        assert paths[name].read_bytes()[:4] == b"\x89PNG"
    assert md == markdown(comparison)


def test_user_trajectory_and_parameters():
    t, X, V, FG = kneestab.knee_bend(60, amplitude=0.05)
    c = compare(t, X, V, FG, params={"m": 70.0, "fiso_e": 20000.0}, coactivation=(0.0,),
                sweeps=False, dynamics=False)
    assert all(v.model.params["m"] == 70.0 for v in c.variants)
    with pytest.raises(ParameterError, match="not used by any variant: nonsense"):
        compare(t, X, V, FG, params={"nonsense": 1.0})
    with pytest.raises(InputError, match="X, V and FG together"):
        compare(t, X)
    with pytest.raises(InputError, match="needs the time t"):
        compare(None, X, V, FG)


def test_cycle_section_floquet_and_perturbations(comparison, tmp_path):
    """Issue 4 §4: per variant the Floquet multipliers beside the frozen-time verdict, the
    perturbation recoveries and the activation region, in JSON, Markdown and figures."""
    d = comparison.to_dict()
    for v, key in zip(comparison.variants, d["variants"]):
        c = d["variants"][key]["cycle"]
        assert c["region_fraction"] == pytest.approx(
            activation_region(v.result).exists.mean())
        flo = c["floquet"]
        radius = max(abs(complex(*z)) for z in flo["multipliers"])
        assert flo["spectral_radius"] == pytest.approx(radius)
        assert flo["stable"] == (radius < 1)
        frozen_whole = c["frozen_time_stable_fraction"] == 1.0
        assert c["verdicts_disagree"] == (frozen_whole != flo["stable"])
        assert len(c["perturbations"]) == 3
        for p in c["perturbations"]:
            assert p["returned"] == (p["time_to_return_s"] is not None)
    paths = write_report(comparison, tmp_path)
    md = paths["markdown"].read_text()
    assert "## Is the cycle really stable?" in md and "Floquet multipliers" in md
    assert "### Optimal co-activation" not in md       # not computed: not reported
    for name in ("activation_regions", "floquet_multipliers", "perturbations"):
        assert paths[name].read_bytes()[:4] == b"\x89PNG"


def test_compare_command(tmp_path):
    t, X, V, FG = kneestab.knee_bend(80)
    csv = tmp_path / "bend.csv"
    np.savetxt(csv, np.c_[t, X, V, FG], delimiter=",", header="t,X,V,FG", comments="")
    # the dynamics are the fixture's tests: here the command's own work (reading, progress)
    out = subprocess.run([sys.executable, "-m", "kneestab", "compare", "--out", str(tmp_path / "r"),
                          "--trajectory", str(csv), "--no-dynamics"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "compare: done (" in out.stderr       # progress is shown (steps of 1 s or more)
    assert "MCR bi" in out.stdout and (tmp_path / "r" / "compare.md").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("t,X\n0,0.7\n")
    out = subprocess.run([sys.executable, "-m", "kneestab", "compare", "--out", str(tmp_path / "s"),
                          "--trajectory", str(bad)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and "lacks the column(s) V, FG" in out.stderr


def test_force_length_and_uncertain_parameter_sweeps(comparison, tmp_path):
    """Research question (d): per variant the force-length grid, the plateau and the
    uncertain parameters are swept, summarised and mapped."""
    d = comparison.to_dict()
    for v in d["variants"].values():
        sweeps = v["sweeps"]
        assert {"force_length_extensor", "plateau_extensor", "flexion_opt_e",
                "flexion_opt_f"} <= set(sweeps)
        fl = sweeps["force_length_extensor"]
        lo, hi = fl["fraction_stable_and_feasible_range"]
        assert 0 <= lo <= v["fraction_stable_and_feasible"] <= hi <= 1
        assert fl["names"] == ["ascending_factor", "descending_factor"]
        for name in ("flexion_opt_e", "flexion_opt_f"):
            assert "whole_cycle_ranges" in sweeps[name]
    for check in d["biarticular_approximation_check"].values():
        assert check["sweeps"]["hip_knee_ratio"]["sets"] == 9
    paths = write_report(comparison, tmp_path)
    assert all(paths[f"sweep_force_length_{k}_{f}"].exists() for k, f in PAPER_VARIANTS)
    assert paths["sweeps_uncertain_parameters"].read_bytes()[:4] == b"\x89PNG"
    assert "## (d) Force-length slopes" in paths["markdown"].read_text()
