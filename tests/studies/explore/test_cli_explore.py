"""``kneestab explore`` on the command line: a store keeps to its study, ``--stop-after``
leaves it incomplete and says so, ``--report-only`` reports what is stored, ``--example``
prints a study file that reads (issue 14, §5). The computing runs go to the shared test
cluster through ``--scheduler``."""
from __future__ import annotations

import json
from collections import Counter

from kneestab import cli
from kneestab.studies.explore import read_rows, read_store_study, read_study
from kneestab.studies.explore.sampling import unit_points
from kneestab.studies.explore.store import ROWS, STUDY_FILE
from tests.studies.explore.support import TINY, study_text, write_study


def _explore(*args) -> list[str]:
    return ["--quiet", "explore", *map(str, args), "--no-dashboard"]


def _summary(out) -> dict:
    return json.loads((out / "explore.json").read_text(encoding="utf-8"))["summary"]


def test_a_store_keeps_to_its_study_and_reports_what_it_holds(tmp_path, client2, capsys):
    address = client2.scheduler.address
    study = write_study(tmp_path, TINY, "tiny.toml")
    other = write_study(tmp_path, study_text(TINY, seed=4), "other.toml")
    out = tmp_path / "out"
    # --stop-after 1: one chunk of five sets, and the report says the store is incomplete
    assert cli.main(_explore(study, "--out", out, "--scheduler", address,
                             "--stop-after", 1)) == 0
    printed = capsys.readouterr().out
    assert "incomplete: 5 of the study's sets are stored" in printed
    assert sorted(p.name for p in (out / ROWS).iterdir()) == ["chunk-000000.parquet"]
    summary = _summary(out)
    assert summary["complete"] is False and summary["sets"] == 5
    assert "(incomplete: resume with the same command)" in \
        (out / "explore.md").read_text(encoding="utf-8")
    stored = read_rows(out)
    assert sorted(set(stored.column("set").to_pylist())) == [0, 1, 2, 3, 4]
    # another study into the same --out is refused, the store untouched
    meta = (out / STUDY_FILE).read_bytes()
    chunk = (out / ROWS / "chunk-000000.parquet").read_bytes()
    assert cli.main(_explore(other, "--out", out, "--scheduler", address)) == 2
    err = capsys.readouterr().err
    assert err.startswith("kneestab: error: ") and err.count("\n") == 1
    assert "holds the results of another study" in err and "--overwrite" in err
    assert (out / STUDY_FILE).read_bytes() == meta
    assert (out / ROWS / "chunk-000000.parquet").read_bytes() == chunk
    # --report-only: the stored rows, nothing computed
    (out / "explore.json").unlink()
    assert cli.main(["--quiet", "explore", "--out", str(out), "--report-only"]) == 0
    assert "incomplete" in capsys.readouterr().out
    summary = _summary(out)
    assert summary["sets"] == 5 and summary["complete"] is False
    assert summary["statuses"] == dict(Counter(stored.column("status").to_pylist()))
    assert {v: s["rows"] for v, s in summary["variants"].items()} == \
        {v: 5 for v in read_study(study).variants}
    assert sorted(p.name for p in (out / ROWS).iterdir()) == ["chunk-000000.parquet"]
    # --overwrite: the other study replaces it
    assert cli.main(_explore(other, "--out", out, "--scheduler", address, "--overwrite",
                             "--stop-after", 2)) == 0
    capsys.readouterr()
    replaced = read_study(other)
    assert read_store_study(out).digest == replaced.digest
    rows = read_rows(out)
    points = replaced.points(unit_points(replaced)[:10])
    assert rows.column("m").to_pylist() == [p["m"] for p in points for _ in range(4)]


def test_report_only_without_a_store_is_an_error(tmp_path, capsys):
    assert cli.main(["explore", "--out", str(tmp_path / "nothing"), "--report-only"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kneestab: error: no study at") and err.count("\n") == 1


def test_the_example_study_file_reads(tmp_path, capsys):
    assert cli.main(["explore", "--example"]) == 0
    text = capsys.readouterr().out
    study = read_study(write_study(tmp_path, text))
    assert study.variants == ("hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi")
    assert study.method == "sobol" and len(study.varied) > 40   # the whole tier-A box
