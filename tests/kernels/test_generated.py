"""generated/ is in sync with derivations/, verified at load, and shipped in the wheel."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import kneestab
from kneestab import ArtefactError
from kneestab import kernels as backend

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"


def test_generated_is_in_sync_with_derivations(tmp_path):
    """Re-derive into a temporary folder under another hash seed than `make derive`'s (0):
    every artefact byte-identical to the committed one shows both that generated/ is in sync
    with derivations/ and that SymPy's set and dict orders do not leak into the output."""
    env = {**os.environ, "PYTHONHASHSEED": "4711"}
    subprocess.run([sys.executable, "-m", "derivations", str(tmp_path)], cwd=ROOT, env=env,
                   check=True, capture_output=True)
    fresh = json.loads((tmp_path / "manifest.json").read_text())
    committed = json.loads((GENERATED / "manifest.json").read_text())
    assert fresh["sources"] == committed["sources"], "derivations/ changed: run `make derive`"
    assert fresh["artefacts"] == committed["artefacts"], "generated/ is stale: run `make derive`"
    for name in fresh["artefacts"]:
        assert (tmp_path / name).read_bytes() == (GENERATED / name).read_bytes(), name
    for lib in ("sympy", "casadi"):
        assert fresh["versions"][lib] == committed["versions"][lib]


def test_manifest_hashes_match_files():
    manifest = json.loads((GENERATED / "manifest.json").read_text())
    for name, digest in manifest["artefacts"].items():
        assert hashlib.sha256((GENERATED / name).read_bytes()).hexdigest() == digest
    for name, digest in manifest["sources"].items():
        assert hashlib.sha256((ROOT / name).read_bytes()).hexdigest() == digest


def test_corrupt_artefact_is_refused(tmp_path):
    shutil.copytree(GENERATED, tmp_path / "g")
    target = tmp_path / "g" / "hinge_mono.c"
    target.write_bytes(target.read_bytes().replace(b"sqrt", b"sqrf", 1))
    with pytest.raises(ArtefactError, match="does not match its manifest hash"):
        backend.Artefacts(tmp_path / "g")
    (tmp_path / "g" / "manifest.json").write_text("{not json")
    with pytest.raises(ArtefactError, match="cannot read"):
        backend.Artefacts(tmp_path / "g")


def test_latex_conditions_are_available():
    names = kneestab.latex_names()
    for name in ("Ge", "Gf", "S", "B", "a1", "a2", "eq14", "Ee", "Ef", "eigenvalues", "case"):
        assert name in names
    assert r"\frac{\partial (G_e f_{me})}{\partial X}" in kneestab.latex("S")
    eq14 = kneestab.latex("eq14")
    assert "E_{e}" in eq14 and "- B E_{f} < 0" in eq14
    assert r"\sin{\left(\beta \right)}" in kneestab.latex("Ge")
    with pytest.raises(kneestab.InputError, match="no LaTeX condition 'nope'"):
        kneestab.latex("nope")


def test_latex_document_compiles_if_latex_present(tmp_path):
    if shutil.which("pdflatex") is None:
        pytest.skip("pdflatex not installed")
    shutil.copy(GENERATED / "hinge_mono.tex", tmp_path)
    subprocess.run(["pdflatex", "-interaction=nonstopmode", "hinge_mono.tex"], cwd=tmp_path,
                   check=True, capture_output=True)


@pytest.mark.slow
def test_wheel_ships_generated_files(tmp_path):
    """`pip install .` (not only editable) must find the kernels: they are in the wheel.

    sdist first, then the wheel from the sdist (what `python -m build` does): both carry them,
    and nothing is written into the source tree."""
    out = subprocess.run([sys.executable, "-m", "build", "--outdir", str(tmp_path), str(ROOT)],
                         capture_output=True, text=True)
    if out.returncode != 0 and "No module named build" in out.stderr:
        pytest.skip("python -m build not installed")
    assert out.returncode == 0, out.stderr[-2000:]
    wheel = next(tmp_path.glob("kneestab-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    manifest = json.loads((GENERATED / "manifest.json").read_text())
    for name in list(manifest["artefacts"]) + ["manifest.json", "__init__.py"]:
        assert f"kneestab/_generated/{name}" in names, name
    assert "kneestab/kernels/csrc/batch.c" in names
    for init in (ROOT / "kneestab").rglob("__init__.py"):  # every subpackage
        if "_generated" not in init.parts:
            assert init.relative_to(ROOT).as_posix() in names, init
    for data in ("bends.c3d", "bends.csv", "press_85kg.csv", "subject.toml"):  # the demo
        assert f"kneestab/demo/data/{data}" in names, data
    # and an installed (not editable) copy finds and compiles them
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                    str(target), str(wheel)], check=True, capture_output=True)
    probe = ("import kneestab, pathlib; m = kneestab.Model(); "
             "r = m.evaluate([0.75], [0.0], [735.75]); "
             "kneestab.kernels.backends.dynamics_for(m.variant); "
             "assert all(f.class_name() == 'External' "
             "for f in kneestab.kernels.backends.variational_for(m.variant)); "
             "print(pathlib.Path(kneestab.__file__).parent, m.backend, r.Ge[0])")
    env = {**os.environ, "PYTHONPATH": str(target), "KNEESTAB_CACHE": str(tmp_path / "cache"),
           "PYTHONDONTWRITEBYTECODE": "1"}
    installed = _tree(target)
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env,
                         capture_output=True, text=True, check=True)
    where, backend_name, Ge = out.stdout.split()
    assert Path(where) == target / "kneestab" and backend_name == "compiled"
    assert 0.1 < float(Ge) < 0.3
    # a read-only install location works: compiling and running write nothing into it
    assert _tree(target) == installed


def _tree(root: Path) -> dict:
    """Every file under ``root`` with its size and modification time."""
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob("*") if p.is_file()}
