"""Remote work and the store (issue 16 §3): ``--scheduler tls://`` with certificates (CLI
options or the study file's ``[scheduler]`` table) on a real local TLS cluster, a client
without them or with another CA refused in words, the address/certificate rules, and a store
that is never unpickled and is refused when another user could have written to it."""
from __future__ import annotations

import logging
import os
import pickle
import shutil
import subprocess
import tomllib

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from kneestab import cli
from kneestab.errors import InputError
from kneestab.studies.explore import read_store_study, study_from_dict
from kneestab.studies.explore import run as run_module
from kneestab.studies.explore.run import remote
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.screen import columns, plausibility_columns, screen
from kneestab.studies.explore.store import open_store, read_rows
from kneestab.studies.explore.study import StudyError, read_study
from tests.studies.explore.support import TINY, study_text, write_study

pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="needs openssl")
SMALL = study_text(TINY, sets=4, chunk=2, variants=["mcr_bi"])


def _openssl(*args, cwd):
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True)


def _authority(folder, name: str) -> dict:
    """A CA and one certificate it signed (for 127.0.0.1 and localhost), PEM files."""
    folder.mkdir(parents=True, exist_ok=True)
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "2",
             "-keyout", f"{name}-ca.key", "-out", f"{name}-ca.pem", "-subj", f"/CN={name} CA",
             cwd=folder)
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{name}.key",
             "-out", f"{name}.csr", "-subj", "/CN=localhost", cwd=folder)
    (folder / "san.ext").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\n")
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{name}-ca.pem", "-CAkey",
             f"{name}-ca.key", "-CAcreateserial", "-days", "2", "-out", f"{name}.pem",
             "-extfile", "san.ext", cwd=folder)
    return {"ca": folder / f"{name}-ca.pem", "cert": folder / f"{name}.pem",
            "key": folder / f"{name}.key"}


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("certs")
    return {"good": _authority(folder, "lab"), "other": _authority(folder, "other")}


@pytest.fixture(scope="module")
def tls_address(certs):
    """A local cluster that speaks TLS only and checks its clients' certificates."""
    from dask.distributed import LocalCluster
    from distributed import Security
    c = certs["good"]
    security = Security(tls_ca_file=str(c["ca"]), tls_scheduler_cert=str(c["cert"]),
                        tls_scheduler_key=str(c["key"]), tls_worker_cert=str(c["cert"]),
                        tls_worker_key=str(c["key"]), tls_client_cert=str(c["cert"]),
                        tls_client_key=str(c["key"]), require_encryption=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tls",
                      security=security, dashboard_address=None, silence_logs=logging.ERROR,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster:
        assert cluster.scheduler_address.startswith("tls://")
        yield cluster.scheduler_address


def test_explore_on_a_tls_scheduler_with_the_cli_certificates(tmp_path, certs, tls_address):
    c = certs["good"]
    study, out = write_study(tmp_path, SMALL), tmp_path / "out"
    assert cli.main(["explore", str(study), "--out", str(out), "--scheduler", tls_address,
                     "--tls-ca-file", str(c["ca"]), "--tls-cert", str(c["cert"]),
                     "--tls-key", str(c["key"])]) == 0
    assert read_rows(out).num_rows == 4


def test_explore_with_the_study_files_scheduler_table(tmp_path, certs, tls_address):
    certs_dir = tmp_path / "certs"
    shutil.copytree(certs["good"]["ca"].parent, certs_dir)
    text = SMALL + (f'\n[scheduler]\naddress = "{tls_address}"\ntls_ca_file = "certs/lab-ca.pem"'
                    '\ntls_client_cert = "certs/lab.pem"\ntls_client_key = "certs/lab.key"\n')
    study, out = write_study(tmp_path, text), tmp_path / "out"
    assert read_study(study).scheduler.tls_ca_file == str((certs_dir / "lab-ca.pem").resolve())
    # the [scheduler] table says where, not what: the digest is the study's without it
    assert read_study(study).digest == read_study(write_study(tmp_path, SMALL, "b.toml")).digest
    assert cli.main(["explore", str(study), "--out", str(out), "--scheduler",
                     "--stop-after", "1"]) == 0
    assert read_rows(out).num_rows == 2


@pytest.mark.parametrize("how", ["tcp", "other CA"])
def test_a_client_without_the_clusters_certificates_is_refused_in_words(
        tmp_path, certs, tls_address, how, monkeypatch, capsys):
    monkeypatch.setattr(run_module, "CONNECT_TIMEOUT", "4s")
    study = write_study(tmp_path, SMALL)
    if how == "tcp":
        extra = ["--scheduler", tls_address.replace("tls://", "tcp://")]
    else:
        o = certs["other"]
        extra = ["--scheduler", tls_address, "--tls-ca-file", str(o["ca"]), "--tls-cert",
                 str(o["cert"]), "--tls-key", str(o["key"])]
    assert cli.main(["explore", str(study), "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and "Traceback" not in err
    assert not (tmp_path / "out" / "rows").exists() or not list((tmp_path / "out" / "rows")
                                                                .glob("*.parquet"))


def test_address_and_certificate_rules(tmp_path, certs):
    c = certs["good"]
    with pytest.raises(InputError, match="is TLS: give the certificates"):
        remote("tls://127.0.0.1:8786")
    with pytest.raises(InputError, match="unencrypted address"):
        remote("tcp://127.0.0.1:8786", tls_ca_file=c["ca"], tls_client_cert=c["cert"])
    with pytest.raises(InputError, match="tls_client_cert missing"):
        remote("tls://127.0.0.1:8786", tls_ca_file=c["ca"])
    with pytest.raises(InputError, match="cannot read it"):
        remote("tls://127.0.0.1:8786", tls_ca_file=tmp_path / "no.pem",
               tls_client_cert=c["cert"])
    with pytest.raises(InputError, match="tcp:// or tls:// only"):
        remote("ws://127.0.0.1:8786")
    r = remote("tls://127.0.0.1:8786", tls_ca_file=c["ca"], tls_client_cert=c["cert"],
               tls_client_key=c["key"])
    assert r.security.require_encryption and r.security.tls_ca_file == str(c["ca"])
    base = tomllib.loads(SMALL)
    for table, match in (({"adress": "tls://h:1"}, "did you mean 'address'"),
                         ({"address": "tls://h:1", "tls_ca_file": "nope.pem",
                           "tls_client_cert": str(c["cert"])}, "no such file"),
                         ({"address": "tls://h:1"}, "is TLS: give the certificates"),
                         ({"address": "tcp://h:1", "tls_ca_file": str(c["ca"]),
                           "tls_client_cert": str(c["cert"])}, "unencrypted"),
                         ({"tls_ca_file": str(c["ca"])}, "needs tls_ca_file and tls_client"),
                         ("tls://h:1", "must be a table")):
        with pytest.raises(StudyError, match=match):
            study_from_dict({**base, "scheduler": table}, base=tmp_path)


def test_cli_tls_options_without_a_scheduler_and_scheduler_without_an_address(tmp_path,
                                                                              capsys, certs):
    study = write_study(tmp_path, SMALL)
    assert cli.main(["explore", str(study), "--out", str(tmp_path / "o"), "--tls-ca-file",
                     str(certs["good"]["ca"])]) == 2
    assert "--tls-ca-file, --tls-cert and --tls-key are for --scheduler" in \
        capsys.readouterr().err
    assert cli.main(["explore", str(study), "--out", str(tmp_path / "o"), "--scheduler"]) == 2
    assert "has none" in capsys.readouterr().err


# --- the store: data only, and only a store nobody else can write -----------------------------
class _Planted:
    """Unpickled, it would create the marker file."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@pytest.fixture()
def store(tmp_path):
    """A store of one computed chunk (two sets of one variant, screened in this process)."""
    study = study_from_dict(tomllib.loads(SMALL))
    plaus = plausibility_columns(study.variants)
    unit = unit_points(study)
    s = open_store(tmp_path / "out", study, columns(study, plaus), len(unit))
    s.write(0, screen(study, 0, unit[0:2], plaus))
    assert read_rows(s.folder).num_rows == 2
    return s


def test_a_planted_pickle_in_the_store_is_never_unpickled(store, tmp_path):
    marker = tmp_path / "unpickled"
    path = store.folder / "rows" / "chunk-000000.parquet"
    table = pq.read_table(path)
    i = table.column_names.index("variant")
    field = pa.field("variant", pa.binary(), metadata={
        b"ARROW:extension:name": b"arrow.py_extension_type",
        b"ARROW:extension:metadata": pickle.dumps(_Planted(marker))})
    planted = table.set_column(i, field, pa.array([b"x"] * table.num_rows, pa.binary()))
    pq.write_table(planted, path)
    (store.folder / "rows" / "chunk-000001.pkl").write_bytes(pickle.dumps(_Planted(marker)))
    with pytest.raises(StudyError, match="numbers and text only"):
        read_rows(store.folder)
    assert not marker.exists()
    assert store.done() == {0}                 # counted by its rows' number, not read


@pytest.mark.parametrize("what", ["folder", "rows", "study.json", "chunk"])
def test_a_store_others_can_write_is_refused(store, what):
    target = {"folder": store.folder, "rows": store.folder / "rows",
              "study.json": store.folder / "study.json",
              "chunk": store.folder / "rows" / "chunk-000000.parquet"}[what]
    os.chmod(target, os.stat(target).st_mode | 0o002)
    with pytest.raises(StudyError, match="writable by everyone.*another user could have"):
        read_rows(store.folder)
    os.chmod(target, os.stat(target).st_mode & ~0o002 | 0o020)
    with pytest.raises(StudyError, match="writable by its group"):
        read_rows(store.folder)


@pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0, reason="chown needs root")
def test_a_store_of_another_user_is_refused(store):
    os.chown(store.folder, 12345, 12345)
    for read in (read_rows, read_store_study):
        with pytest.raises(StudyError, match="belongs to another user"):
            read(store.folder)
    study = store.study
    with pytest.raises(StudyError, match="belongs to another user"):
        open_store(store.folder, study, store.columns, store.total_sets)


def test_a_new_store_is_private_whatever_the_umask(tmp_path):
    old = os.umask(0o002)
    try:
        study = study_from_dict(tomllib.loads(SMALL))
        plaus = plausibility_columns(study.variants)
        s = open_store(tmp_path / "new", study, columns(study, plaus), 4)
    finally:
        os.umask(old)
    for path in (s.folder, s.folder / "rows", s.folder / "study.json"):
        assert os.stat(path).st_mode & 0o022 == 0, path
