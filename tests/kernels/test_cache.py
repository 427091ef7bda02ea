"""Compile cache, concurrent first imports, forced backends, interpreter fallback (issue §3)."""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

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
def test_eight_concurrent_first_imports_compile_once(tmp_path):
    """8 processes on an empty cache: exactly one compile of the library (the others wait
    for it), no half-written files, identical results."""
    env = {**os.environ, "KNEESTAB_CACHE": str(tmp_path / "cache")}
    env.pop("KNEESTAB_BACKEND", None)
    procs = [subprocess.Popen([sys.executable, "-c", PROBE], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(8)]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err[-3000:]
        results.append(out)
    import json
    parsed = [json.loads(r.strip().splitlines()[-1]) for r in results]
    assert all(p["backend"] == "compiled" and p["Ge"] == parsed[0]["Ge"] for p in parsed)
    cache = tmp_path / "cache"
    assert len(list(cache.glob("kneestab-hinge_mono-*.so"))) == 1
    log = (cache / "build.log").read_text().splitlines()
    assert len([line for line in log if line.startswith("kneestab-hinge_mono-")]) == 1, log
    assert not list(cache.glob(".build-*"))


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncate", "overwrite", "no_digest"])
def test_corrupt_cached_library_is_rebuilt_not_loaded(tmp_path, damage):
    first = _json(_probe(tmp_path))
    lib = next((tmp_path / "cache").glob("kneestab-hinge_mono-*.so"))
    data = lib.read_bytes()
    if damage == "truncate":
        lib.write_bytes(data[:len(data) // 3])
    elif damage == "overwrite":   # same length, garbage in the middle
        lib.write_bytes(data[:4096] + b"\xde\xad" * 2048 + data[8192:])
    else:                         # e.g. a crash between the library and its digest
        lib.with_name(lib.name + ".sha256").unlink()
    again = _json(_probe(tmp_path))
    assert again["backend"] == "compiled" and again["Ge"] == first["Ge"]
    assert lib.read_bytes() == data       # rebuilt: the same sources give the same library
    log = (tmp_path / "cache" / "build.log").read_text()
    assert "replaced a corrupt file" in log


@pytest.mark.slow
def test_library_with_a_wrong_abi_is_rebuilt(tmp_path):
    """A cached library with a valid digest but the wrong ABI (e.g. left by another kneestab
    version): detected when loaded, rebuilt, and the compiled kernels run."""
    import hashlib
    first = _json(_probe(tmp_path))
    lib = next((tmp_path / "cache").glob("kneestab-hinge_mono-*.so"))
    fake = tmp_path / "fake.c"
    fake.write_text("int ks_abi_version(void) { return 99; }\n")
    subprocess.run(["cc", "-shared", "-fPIC", str(fake), "-o", str(lib)], check=True)
    lib.with_name(lib.name + ".sha256").write_text(
        hashlib.sha256(lib.read_bytes()).hexdigest() + "\n")
    again = _json(_probe(tmp_path))
    assert again["backend"] == "compiled" and again["Ge"] == first["Ge"]
    assert not again["warnings"]


@pytest.mark.slow
def test_stale_casadi_version_builds_a_new_library(tmp_path, monkeypatch):
    from kneestab import kernels
    from kneestab.kernels import cache as backend
    monkeypatch.setenv("KNEESTAB_CACHE", str(tmp_path))
    art = kernels.artefacts()
    a = backend.build_library(art, "hinge_mono")
    monkeypatch.setattr(backend, "_casadi_version", lambda: "0.0.0-stale")
    b = backend.build_library(art, "hinge_mono")
    assert a != b and b.exists()


@pytest.mark.slow
@pytest.mark.parametrize("where", ["cache", "home"])
def test_unwritable_cache_or_home_uses_a_temporary_cache(tmp_path, where):
    """A cache folder that cannot be created (read-only home, a file in the way): the
    kernels are compiled into a per-user temporary folder, with one clear warning."""
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("")
    env = {"TMPDIR": str(tmp_path / "tmp"), "KNEESTAB_CACHE": str(blocker / "cache")}
    if where == "home":
        env = {"TMPDIR": str(tmp_path / "tmp"), "HOME": str(blocker), "XDG_CACHE_HOME": ""}
    (tmp_path / "tmp").mkdir()
    full = {**os.environ, **env}
    for key in ("KNEESTAB_BACKEND",) + (("KNEESTAB_CACHE",) if where == "home" else ()):
        full.pop(key, None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=full, capture_output=True,
                         text=True, timeout=300)
    res = _json(out)
    assert res["backend"] == "compiled"
    assert len(res["warnings"]) == 1 and "not writable" in res["warnings"][0]
    assert list((tmp_path / "tmp").glob("kneestab-cache-*/kneestab-hinge_mono-*.so"))


@pytest.mark.slow
def test_cache_key_covers_compiler_flags(tmp_path, monkeypatch):
    from kneestab import kernels
    from kneestab.kernels import cache as backend
    monkeypatch.setenv("KNEESTAB_CACHE", str(tmp_path))
    art = kernels.artefacts()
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
def test_no_compiler_on_path_falls_back_with_the_same_numbers(tmp_path):
    """The compiler hidden from PATH (and CC unset): the interpreter, one warning, the same
    numbers as the compiled path."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python").symlink_to(sys.executable)
    env = {**os.environ, "PATH": str(bin_dir), "KNEESTAB_CACHE": str(tmp_path / "cache")}
    for key in ("CC", "KNEESTAB_BACKEND"):
        env.pop(key, None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, timeout=300)
    res = _json(out)
    assert res["backend"] == "interpreter" and len(res["warnings"]) == 1
    assert "no C compiler" in res["warnings"][0]
    ref = _json(_probe(tmp_path / "ok"))
    assert res["Ge"] == pytest.approx(ref["Ge"], rel=1e-12)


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


def test_cache_key_covers_the_instruction_set(tmp_path, monkeypatch):
    """A cache shared by machines with other processors: the target's predefined macros
    (__AVX2__, ...) are part of the key, so no machine loads a library built for another."""
    from kneestab import kernels
    from kneestab.kernels import cache
    monkeypatch.setenv("KNEESTAB_CACHE", str(tmp_path))
    art = kernels.artefacts()
    native = cache.target_flags(tuple(kernels.cache.config.compiler()))
    assert "#define __STDC__ 1" in native[1]   # the macros were read
    a = cache.build_library(art, "hinge_mono")
    monkeypatch.setattr(cache, "target_flags",
                        lambda cc: (native[0], native[1] + "#define __OTHER_CPU__ 1\n"))
    b = cache.build_library(art, "hinge_mono")
    assert a != b and a.exists() and b.exists()
