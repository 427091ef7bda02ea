"""The names the derivations own are read from the generated metadata, never restated: every
kernel field the runtime asks for by name exists in the metadata (a typo, or an output the
derivations dropped, fails here rather than in a user's analysis)."""
from __future__ import annotations

import ast
import json
from pathlib import Path

import kneestab
from kneestab.core import Result
from kneestab.kernels import artefacts

PACKAGE = Path(kneestab.__file__).resolve().parent
#: variables and attributes that hold a ``Result`` in the runtime's code (``res``,
#: ``v.result``, ``sol.frozen``, ...)
RESULT_VARIABLES = {"res", "frozen"}
RESULT_ATTRIBUTES = {"res", "result", "frozen"}
#: variables holding ``Model.kinematics`` output
KINEMATICS_HOLDERS = {"path", "k", "kin"}


def _vocabulary():
    art = artefacts()
    sample, kinematics = set(), set()
    for meta in art.variants.values():
        sample |= set(meta["sample"]["outputs"])
        kinematics |= set(meta["kinematics"]["outputs"])
    outputs = sample | kinematics | set(art.kernels["legpress"]["sample"]["outputs"])
    parameters = {p["name"] for meta in list(art.variants.values()) + [art.kernels["legpress"]]
                  for p in meta["parameters"]}
    return sample, kinematics, outputs, parameters


def _holder(node) -> str | None:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    return None


def _holds_result(node) -> bool:
    return (isinstance(node, ast.Name) and node.id in RESULT_VARIABLES) or \
        (isinstance(node, ast.Attribute) and node.attr in RESULT_ATTRIBUTES)


def runtime_names(package: Path = PACKAGE):
    """(where, kind, name) of every metadata name the runtime's source asks for."""
    for path in sorted(package.rglob("*.py")):
        where = path.relative_to(package.parent)
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and _holds_result(node.value) \
                    and isinstance(node.ctx, ast.Load):
                yield f"{where}:{node.lineno}", "result", node.attr
            elif isinstance(node, ast.Subscript) and _holder(node.value) in KINEMATICS_HOLDERS \
                    and isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, str):
                yield f"{where}:{node.lineno}", "kinematics", node.slice.value
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                    and node.func.attr == "index" and "outputs" in ast.unparse(node.func.value) \
                    and node.args and isinstance(node.args[0], ast.Constant):
                yield f"{where}:{node.lineno}", "output", node.args[0].value
            elif isinstance(node, ast.Call) and getattr(node.func, "id", "") == "getattr" \
                    and len(node.args) >= 2 and _holds_result(node.args[0]) \
                    and isinstance(node.args[1], ast.JoinedStr):
                # getattr(r, f"S_{t}") for the chain-rule terms
                pattern = node.args[1]
                for term in artefacts().names["terms"]:
                    text = "".join(v.value if isinstance(v, ast.Constant) else term
                                   for v in pattern.values)
                    yield f"{where}:{node.lineno}", "result", text


def test_every_field_the_runtime_asks_for_is_in_the_metadata():
    sample, kinematics, outputs, _ = _vocabulary()
    result_api = {n for n in dir(Result) if not n.startswith("__")} | {
        "model", "prescribed", "t", "X", "V", "FG"}
    known = {"result": sample | result_api, "kinematics": kinematics, "output": outputs}
    found = list(runtime_names())
    assert len(found) > 100          # the scan sees the runtime's uses
    missing = [f"{w}: {kind} field {name!r}" for w, kind, name in found
               if name not in known[kind]]
    assert not missing, "\n".join(missing)


def test_names_json_is_the_vocabulary_of_the_variants():
    names = artefacts().names
    assert set(names["variants"]) == set(artefacts().variants)
    assert kneestab.KNEES == tuple(names["knees"]) and kneestab.FLEXORS == tuple(names["flexors"])
    for meta in artefacts().variants.values():
        fields = meta["sample"]["fields"]
        assert list(fields) == meta["sample"]["outputs"]           # a unit for every output
        assert all(f["unit"] is not None and f["meaning"] for f in fields.values())
        assert meta["sample"]["inputs"] == names["sample_inputs"]
        assert set(meta["sample"]["undefined_where_unsolvable"]) <= set(fields)
        assert {f"S_{t}" for t in names["terms"]} <= set(fields)


def test_a_misspelt_field_would_be_caught(tmp_path):
    """The scan reports a Result field the metadata lacks (the test can fail)."""
    fake = tmp_path / "kneestab"
    fake.mkdir()
    (fake / "bad.py").write_text("def f(res):\n    return res.Gee + res.Ge\n")
    sample, *_ = _vocabulary()
    bad = [n for _, kind, n in runtime_names(fake) if n not in sample]
    assert bad == ["Gee"]


def test_result_reports_units_from_the_metadata(model):
    t, X, V, FG = kneestab.knee_bend(20)
    res = model.evaluate(X, V, FG, t=t)
    meta = json.loads((Path(artefacts().root) / "hinge_mono.json").read_text())
    assert res.fields["S"]["unit"] == meta["sample"]["fields"]["S"]["unit"] == "N/m"
    assert res.case.dtype.kind == "i" and res.stable.dtype == bool
