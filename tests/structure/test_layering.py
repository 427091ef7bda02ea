"""The runtime's layers, checked by parsing every module (README: Architecture).

base (errors, config, _validate, _files, _progress, _protocol) <- kernels <- core <- dynamics <- studies
<- report <- demo <- cli, with data (measured data) and legpress (identification) beside
core; no SymPy or derivations at run time; matplotlib only in report/, never pyplot; no
module imports another's private names or reads another object's private attributes.

One narrow exception (``PLOT_EXCEPTION``): ``Result``, ``Comparison`` and ``SweepResult`` (core
and studies) have a ``plot()`` method for notebooks that imports ``kneestab.report`` inside the
method. It is allowed only for imports of ``kneestab.report...`` written inside a function named
``plot`` in core/ or studies/: the report package is then loaded only when plot() is called, so
core and studies stay matplotlib-free at import (tests/report/test_notebook.py checks that)
and nothing else of them may depend on report/.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "kneestab"
BASE = {"errors", "config", "_validate", "_files", "_progress", "_protocol"}
#: layer -> the layers its modules may import (besides its own)
ALLOWED = {
    "base": set(),
    "kernels": {"base"},
    "data": {"base", "kernels"},
    "core": {"base", "kernels"},
    "dynamics": {"base", "kernels", "core"},
    "dynamics.cvodes": {"base"},        # the CVODES helper, which legpress uses too
    "legpress": {"base", "kernels", "data", "dynamics.cvodes"},
    "studies": {"base", "kernels", "core", "dynamics", "data", "legpress"},
    "report": {"base", "kernels", "core", "dynamics", "data", "legpress", "studies"},
    "demo": {"base", "kernels", "core", "dynamics", "data", "legpress", "studies", "report"},
    "cli": {"base", "kernels", "core", "dynamics", "data", "legpress", "studies", "report",
            "demo", "facade"},
}
for _deps in ALLOWED.values():          # who may import dynamics/ may import its cvodes
    if "dynamics" in _deps:
        _deps.add("dynamics.cvodes")
ALLOWED["dynamics"].add("dynamics.cvodes")
#: layers whose functions named ``plot`` may import kneestab.report (module docstring)
PLOT_EXCEPTION = {"core", "studies"}
#: reading these private attributes of other objects is the language's or a library's API
PRIVATE_OK = {"_asdict", "_fields", "_replace", "_make"}


def modules(package: Path = PACKAGE):
    for path in sorted(package.rglob("*.py")):
        rel = path.relative_to(package.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def layer_of(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "facade"                   # kneestab/__init__.py: the public API
    if parts[1] in BASE:
        return "base"
    if parts[1] == "__main__":
        return "cli"
    if parts[1] == "dynamics" and len(parts) > 2 and parts[2] == "cvodes":
        return "dynamics.cvodes"
    return parts[1]


def allowed(source: str, target: str) -> bool:
    return source == "facade" or source == target or target in ALLOWED[source]


def _enclosing_functions(tree) -> dict[int, str]:
    """id(import node) -> name of the innermost function it is written in."""
    inside = {}

    def visit(node, function):
        for child in ast.iter_child_nodes(node):
            name = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                else function
            if isinstance(child, (ast.Import, ast.ImportFrom)) and function is not None:
                inside[id(child)] = function
            visit(child, name)

    visit(tree, None)
    return inside


def imports(path: Path, module: str, *, with_function: bool = False):
    """(line, imported module, names) for every import in the file, relative ones resolved;
    with ``with_function``, a fourth item: the innermost function the import is in (or None)."""
    tree = ast.parse(path.read_text())
    inside = _enclosing_functions(tree)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(tree):
        extra = (inside.get(id(node)),) if with_function else ()
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield (node.lineno, alias.name, [], *extra)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            yield (node.lineno, base, [a.name for a in node.names], *extra)


def plot_exception(source: str, target: str, function: str | None) -> bool:
    """The one allowed upward import: kneestab.report inside a core/studies ``plot``."""
    return (source in PLOT_EXCEPTION and function == "plot"
            and (target == "kneestab.report" or target.startswith("kneestab.report.")))


def submodule(parent: str, name: str, package: Path = PACKAGE) -> bool:
    path = package.parent.joinpath(*parent.split("."), name)
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


def violations(package: Path = PACKAGE):
    for module, path in modules(package):
        source = layer_of(module)
        for line, target, names, function in imports(path, module, with_function=True):
            where = f"{path.relative_to(package.parent)}:{line}"
            if plot_exception(source, target, function):
                continue
            top = target.split(".")[0]
            if top in ("sympy", "derivations"):
                yield f"{where}: imports {target} (the runtime never needs SymPy)"
            if top == "matplotlib" and source != "report":
                yield f"{where}: imports matplotlib outside kneestab/report/"
            if target.startswith("matplotlib.pyplot") or (target == "matplotlib"
                                                          and "pyplot" in names):
                yield f"{where}: imports pyplot (figures are matplotlib.figure.Figure objects)"
            if top != "kneestab":
                continue
            targets = [target]
            if target in ("kneestab",) or names and all(submodule(target, n, package) for n in names):
                targets = [f"{target}.{n}" for n in names] if names else [target]
            for t in targets:
                if not allowed(source, layer_of(t)):
                    yield f"{where}: {module} ({source}) imports {t} ({layer_of(t)})"
            for n in names:
                if n.startswith("_") and not submodule(target, n, package) and target != module:
                    yield f"{where}: imports the private name {n} from {target}"


def _own_private_names(tree) -> set[str]:
    """Private attributes a module defines: assigned on an object, or methods and class
    attributes of its classes."""
    own = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            own.add(node.attr)
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    own.add(item.name)
                elif isinstance(item, (ast.Assign, ast.AnnAssign)):
                    for t in (item.targets if isinstance(item, ast.Assign) else [item.target]):
                        if isinstance(t, ast.Name):
                            own.add(t.id)
    return own


def private_attribute_reads(package: Path = PACKAGE):
    """Reads of ``obj._name`` where ``_name`` is not the module's own private attribute."""
    for _, path in modules(package):
        tree = ast.parse(path.read_text())
        own = _own_private_names(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                    and not node.attr.startswith("__") and node.attr not in PRIVATE_OK \
                    and node.attr not in own:
                yield (f"{path.relative_to(package.parent)}:{node.lineno}: reads "
                       f"{ast.unparse(node)}")


def test_imports_follow_the_layers():
    found = list(violations())
    assert not found, "\n".join(found)


def test_no_private_attributes_of_other_objects():
    found = list(private_attribute_reads())
    assert not found, "\n".join(found)


@pytest.mark.parametrize("module, expected", [("kneestab.core.model", "core"),
                                              ("kneestab.errors", "base"),
                                              ("kneestab.dynamics.cvodes", "dynamics.cvodes"),
                                              ("kneestab", "facade")])
def test_layer_names(module, expected):
    assert layer_of(module) == expected


def test_the_checker_sees_a_violation(tmp_path):
    """A core module importing a study, SymPy and pyplot is caught (the test can fail)."""
    bad = tmp_path / "kneestab" / "core"
    bad.mkdir(parents=True)
    (tmp_path / "kneestab" / "__init__.py").write_text("")
    (bad / "__init__.py").write_text("")
    (bad / "bad.py").write_text("import sympy\nimport matplotlib.pyplot as plt\n"
                                "from kneestab.studies.compare import compare\n"
                                "from kneestab.core.model import _private\n"
                                "def f(model):\n    return model._meta\n")
    (bad / "plots.py").write_text("from kneestab.report import figures\n"
                                  "def plot(self):\n    from kneestab.report import figures\n"
                                  "    import matplotlib\n"
                                  "def draw(self):\n    from kneestab.report.sweeps import s\n")
    (tmp_path / "kneestab" / "report").mkdir()
    (tmp_path / "kneestab" / "report" / "__init__.py").write_text("")
    (tmp_path / "kneestab" / "report" / "figures.py").write_text("")
    package = tmp_path / "kneestab"
    found = "\n".join(violations(package)) + "\n".join(private_attribute_reads(package))
    for what in ("imports sympy", "matplotlib outside", "imports pyplot", "(studies)",
                 "private name _private", "reads model._meta", "plots.py:1:", "plots.py:4:",
                 "plots.py:6:"):
        assert what in found, (what, found)
    assert "plots.py:3:" not in found, found     # the plot() exception, and only it
