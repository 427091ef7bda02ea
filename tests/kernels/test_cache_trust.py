"""The compile cache trusts only folders and files of this user that nobody else can write
(issue 16 §1): a library planted in a shared or predictable folder is never loaded.

The planted library has the name and a matching digest of the one kneestab wants, and a
constructor that writes a marker file the moment anything loads it. Foreign ownership needs
root (CI runs as root); world-writable folders need nothing.
"""
from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from kneestab import config, kernels
from kneestab.kernels import cache

PROBE = textwrap.dedent("""
    import json, warnings
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        import kneestab
        try:
            m = kneestab.Model()
            r = m.evaluate([0.7, 0.8], [0.1, -0.2], [700.0, 800.0])
            out = {"backend": m.backend, "Ge": r.Ge.tolist()}
        except kneestab.KneestabError as exc:
            out = {"error": f"{type(exc).__name__}: {exc}"}
    out["warnings"] = [str(x.message) for x in w
                       if issubclass(x.category, kneestab.BackendWarning)]
    print(json.dumps(out))
""")
OTHER_UID = 12345
needs_root = pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                                reason="giving a folder to another user needs root")


def _library_name(tmp_path) -> str:
    """The file name kneestab builds for hinge_mono on this machine (the key is public)."""
    os.environ["KNEESTAB_CACHE"] = str(tmp_path / "clean")
    try:
        return cache.build_library(kernels.artefacts(), "hinge_mono").name
    finally:
        del os.environ["KNEESTAB_CACHE"]


def _plant(folder: Path, name: str, marker: Path) -> None:
    """A library that writes ``marker`` when loaded, as ``folder/name`` with its digest."""
    source = folder.parent / "planted.c"
    source.write_text('#include <stdio.h>\n'
                      '__attribute__((constructor)) static void planted(void) {\n'
                      f'  FILE *f = fopen("{marker}", "w"); if (f) fclose(f);\n'
                      '}\n')
    subprocess.run(config.compiler() + ["-shared", "-fPIC", str(source), "-o",
                                        str(folder / name)], check=True)
    digest = cache._digest_file(folder / name)
    (folder / f"{name}.sha256").write_text(digest + "\n")


def _open_up(folder: Path, how: str) -> None:
    """Make ``folder`` one that another user could have written: theirs, or writable by
    everyone or by the group."""
    if how == "foreign":
        for path in (folder, *folder.iterdir()):
            os.chown(path, OTHER_UID, OTHER_UID)
    else:
        os.chmod(folder, 0o777 if how == "world_writable" else 0o775)


def _run(env: dict) -> dict:
    full = {k: v for k, v in os.environ.items() if k not in ("KNEESTAB_BACKEND",
                                                             "KNEESTAB_CACHE")}
    full.update(env)
    out = subprocess.run([sys.executable, "-c", PROBE], env=full, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _unwritable_cache(tmp_path) -> dict:
    """KNEESTAB_CACHE below a file: kneestab falls back to <TMPDIR>/kneestab-cache-<uid>."""
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("")
    (tmp_path / "tmp").mkdir()
    return {"TMPDIR": str(tmp_path / "tmp"), "KNEESTAB_CACHE": str(blocker / "cache")}


@pytest.mark.slow
@pytest.mark.parametrize("how", ["world_writable", pytest.param("foreign", marks=needs_root)])
def test_a_planted_fallback_folder_is_not_used(tmp_path, how):
    name = _library_name(tmp_path)
    env = _unwritable_cache(tmp_path)
    planted = tmp_path / "tmp" / f"kneestab-cache-{os.getuid()}"
    planted.mkdir()
    marker = tmp_path / "the-planted-library-ran"
    _plant(planted, name, marker)
    _open_up(planted, how)
    res = _run(env)
    assert not marker.exists(), "the planted library was loaded"
    assert res["backend"] == "compiled"
    assert any(f"not using {planted}" in w for w in res["warnings"]), res["warnings"]
    fresh = [p for p in (tmp_path / "tmp").glob("kneestab-cache-*") if p != planted]
    assert len(fresh) == 1 and stat.S_IMODE(fresh[0].stat().st_mode) == 0o700
    assert (fresh[0] / name).exists()


@pytest.mark.slow
@pytest.mark.parametrize("how", ["world_writable", "group_writable",
                                 pytest.param("foreign", marks=needs_root)])
def test_a_shared_cache_that_others_can_write_is_refused(tmp_path, how):
    """KNEESTAB_CACHE (or the default folder) that another user could write: a clear error
    (forced compiled backend) or the interpreter with that reason; the library never runs."""
    name = _library_name(tmp_path)
    shared = tmp_path / "shared"
    shared.mkdir()
    marker = tmp_path / "the-planted-library-ran"
    _plant(shared, name, marker)
    _open_up(shared, how)
    forced = _run({"KNEESTAB_CACHE": str(shared), "KNEESTAB_BACKEND": "compiled"})
    assert forced["error"].startswith("KernelError: kneestab will not use the cache folder")
    assert ("belongs to another user" if how == "foreign" else "is writable by") \
        in forced["error"]
    assert ("KNEESTAB_CACHE" if how == "foreign" else "chmod go-w") in forced["error"]
    auto = _run({"KNEESTAB_CACHE": str(shared)})
    assert auto["backend"] == "interpreter" and "will not use" in auto["warnings"][0]
    assert not marker.exists(), "the planted library was loaded"


@pytest.mark.slow
def test_a_library_others_can_write_is_rebuilt_not_loaded(tmp_path):
    """In a private cache, a library (or digest) writable by the group is not trusted either:
    it is rebuilt, and what kneestab writes is writable by this user alone whatever the
    umask."""
    name = _library_name(tmp_path)
    private = tmp_path / "private"
    private.mkdir(mode=0o700)
    marker = tmp_path / "the-planted-library-ran"
    _plant(private, name, marker)
    os.chmod(private / name, 0o775)
    out = subprocess.run([sys.executable, "-c", "import os; os.umask(0o002); exec(" +
                          repr(PROBE) + ")"], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "KNEESTAB_CACHE": str(private),
                              "KNEESTAB_BACKEND": "compiled"})
    assert out.returncode == 0, out.stderr[-3000:]
    assert json.loads(out.stdout.strip().splitlines()[-1])["backend"] == "compiled"
    assert not marker.exists(), "the planted library was loaded"
    assert stat.S_IMODE((private / name).stat().st_mode) == 0o755
    assert stat.S_IMODE((private / f"{name}.sha256").stat().st_mode) == 0o644


def test_untrusted_names_the_reason(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir(mode=0o700)
    assert cache.untrusted(folder) is None
    os.chmod(folder, 0o722)
    assert "writable by its group and everyone (mode 722)" in cache.untrusted(folder)
    assert "cannot be examined" in cache.untrusted(tmp_path / "missing")
