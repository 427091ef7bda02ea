"""Compile cache, concurrent first imports, forced backends, interpreter fallback (issue §3)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PROBE = textwrap.dedent("""
    import json, warnings, sys
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        import kneestab
        m = kneestab.Model()
        r = m.evaluate([0.7, 0.8], [0.1, -0.2], [700.0, 800.0])
    print(json.dumps({"backend": m.backend, "Ge": r.Ge.tolist(),
                      "warnings": [str(x.message) for x in w
                                   if issubclass(x.category, kneestab.BackendWarning)]}))
""")


def _probe(tmp_path, **env):
    full = {**os.environ, "KNEESTAB_CACHE": str(tmp_path / "cache"), **env}
    if "KNEESTAB_BACKEND" not in env:
        full.pop("KNEESTAB_BACKEND", None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=full, capture_output=True, text=True,
                         timeout=300)
    return out


def _json(out):
    import json
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_compiles_once_into_the_cache_and_reuses_it(tmp_path):
    first = _json(_probe(tmp_path))
    libs = list((tmp_path / "cache").glob("kneestab-hinge_mono-*.so"))
    assert first["backend"] == "compiled" and len(libs) == 1 and not first["warnings"]
    mtime = libs[0].stat().st_mtime_ns
    second = _json(_probe(tmp_path))
    assert second["Ge"] == first["Ge"]
    assert [p.stat().st_mtime_ns for p in (tmp_path / "cache").glob("kneestab-*.so")] == [mtime]
    assert not list((tmp_path / "cache").glob(".build-*")), "temporary build folders left behind"


@pytest.mark.slow
def test_concurrent_first_imports_are_safe(tmp_path):
    env = {**os.environ, "KNEESTAB_CACHE": str(tmp_path / "cache")}
    procs = [subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-3000:]
        results.append(out)
    import json
    parsed = [json.loads(r.strip().splitlines()[-1]) for r in results]
    assert all(p["backend"] == "compiled" and p["Ge"] == parsed[0]["Ge"] for p in parsed)
    assert len(list((tmp_path / "cache").glob("kneestab-*.so"))) == 1


@pytest.mark.slow
def test_cache_key_covers_compiler_flags(tmp_path, monkeypatch):
    from kneestab import backend
    monkeypatch.setenv("KNEESTAB_CACHE", str(tmp_path))
    art = backend.artefacts()
    a = backend.build_library(art, "hinge_mono")
    monkeypatch.setattr(backend, "CFLAGS", backend.CFLAGS + ["-DKNEESTAB_TEST_FLAG"])
    b = backend.build_library(art, "hinge_mono")
    assert a != b and a.exists() and b.exists()


@pytest.mark.slow
def test_no_compiler_falls_back_to_interpreter_with_one_warning(tmp_path):
    res = _json(_probe(tmp_path, CC=str(tmp_path / "no-such-compiler")))
    assert res["backend"] == "interpreter"
    assert len(res["warnings"]) == 1 and "interpreter" in res["warnings"][0]
    ref = _json(_probe(tmp_path / "ok"))
    assert res["Ge"] == pytest.approx(ref["Ge"], rel=1e-13)


@pytest.mark.slow
def test_failing_compiler_falls_back(tmp_path):
    bad = tmp_path / "badcc"
    bad.write_text("#!/bin/sh\nif [ \"$1\" = --version ]; then echo badcc 1.0; exit 0; fi\n"
                   "echo 'error: broken compiler' >&2; exit 1\n")
    bad.chmod(0o755)
    res = _json(_probe(tmp_path, CC=str(bad)))
    assert res["backend"] == "interpreter" and "broken compiler" in res["warnings"][0]


@pytest.mark.slow
def test_forced_backends(tmp_path):
    assert _json(_probe(tmp_path, KNEESTAB_BACKEND="interpreter"))["backend"] == "interpreter"
    assert _json(_probe(tmp_path, KNEESTAB_BACKEND="compiled"))["backend"] == "compiled"
    out = _probe(tmp_path, KNEESTAB_BACKEND="compiled", CC=str(tmp_path / "none"))
    assert out.returncode != 0 and "KernelError" in out.stderr
    out = _probe(tmp_path, KNEESTAB_BACKEND="gpu")
    assert out.returncode != 0 and "KNEESTAB_BACKEND='gpu'" in out.stderr
