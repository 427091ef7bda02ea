"""``python -m derivations [OUT]``: derive every variant and write the kernels into OUT.

Writes (byte-identical on every run with the pinned SymPy/CasADi):
  <variant>.c          the variant's kernels (prepare, sample, kinematics) in one translation
                       unit, compiled on first use of that variant
  <variant>_vector.c   the sample and kinematics kernels again, each instruction on a vector
                       of samples (``simd_c``), compiled into the same library
  <variant>_dynamics.c Eq. 10 as an ODE with its derivatives, compiled on first simulation
  <variant>_variational.c  Eq. 10 with its variational equation at one instant, its Jacobian
                       and Hessian with the piecewise laws' branches held (modes), and the
                       modes, compiled on the first Floquet optimum (its collocation form)
  <function>.casadi    the same kernels for CasADi's interpreter (no-compiler fallback)
  <variant>.json       inputs, outputs, parameters (defaults, units, sources), the
                       analytical conditions as LaTeX (one line, display blocks, mathtext),
                       and why the conditions only other variants have are absent
  <variant>.tex        the analytical conditions as a LaTeX document (amsmath only)
  legpress_*.casadi    the leg-press identification model (interpreter only)
  legpress.json        its parameters and kernel outputs
  names.json           the vocabulary the runtime reads: variants, S/B terms, input orders
  manifest.json        SHA-256 of derivation sources and artefacts, tool versions
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import sympy as sp

from . import latex, legpress, names
from .dynamics import INPUTS as DYNAMICS_INPUTS
from .dynamics import STATE, dynamics_function, variational_functions, with_derivatives
from .simd_c import block_source
from .to_casadi import casadi_function
from .variant import FLEXORS, GEOMETRIES, KINEMATICS, SAMPLE_INPUTS, Variant

ROOT = Path(__file__).resolve().parent
PINNED = {"sympy": "1.14.0", "casadi": "3.8.2"}


def _write(path: Path, data: bytes) -> None:
    """Atomic write: a half-written artefact never replaces a good one."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.chmod(tmp, 0o644)  # mkstemp makes 0600
    os.replace(tmp, path)


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class Clock:
    def __init__(self):
        self.t0 = self.t = time.perf_counter()

    def step(self, what: str) -> None:
        now = time.perf_counter()
        print(f"  {now - self.t:6.2f} s  {what}", flush=True)
        self.t = now


def metadata(variant, prepare_fn, sample_fn, kinematics_fn, dynamics_fn, variational,
             conds) -> dict:
    return {
        "variant": variant.name, "knee": variant.knee, "flexor": variant.flexor_name,
        "parameters": [{"name": p.name, "default": p.default, "unit": p.unit,
                        "description": p.description, "source": p.source,
                        "domain": p.domain, "knee_internal": p.knee_internal}
                       for p in variant.parameters],
        "prepare": {"function": prepare_fn.name(), "derived": variant.derived_names,
                    "range": ["X_min", "X_max"], "constraints": variant.constraints_meta,
                    "n_out": prepare_fn.numel_out(0)},
        "sample": {"function": sample_fn.name(), "inputs": SAMPLE_INPUTS,
                   "outputs": variant.sample.output_names, "n_out": sample_fn.numel_out(0),
                   "n_instructions": sample_fn.n_instructions(),
                   "fields": names.sample_fields(variant.sample.output_names),
                   "undefined_where_unsolvable": list(names.UNDEFINED_WHERE_UNSOLVABLE)},
        "c_source": f"{variant.name}.c",
        "vector_source": f"{variant.name}_vector.c",
        "dynamics": {"function": dynamics_fn.name(), "c_source": f"{dynamics_fn.name()}.c",
                     "state": STATE, "inputs": DYNAMICS_INPUTS},
        "variational": {"functions": [fn.name() for fn in variational],
                        "c_source": f"{variant.name}_variational.c"},
        "kinematics": {"function": kinematics_fn.name(), "outputs": KINEMATICS,
                       "n_out": kinematics_fn.numel_out(0)},
        "coordinate": variant.geometry.coordinate_name,
        "reference_knee_depth": variant.geometry.reference_knee_depth,
        "range": variant.geometry.valid_range,
        "latex": conds["latex"],
        "latex_display": conds["display"],
        "mathtext": conds["mathtext"],
        "conditions_unavailable": latex.unavailable(variant),
    }


def _c_code(name: str, functions) -> bytes:
    """C of several CasADi Functions in one translation unit."""
    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for fn in functions:
            gen.add(fn)
        gen.generate(tmp + os.sep)
        return Path(tmp, f"{name}.c").read_bytes()


def derive(out: Path) -> dict:
    for lib, version in PINNED.items():
        have = {"sympy": sp.__version__, "casadi": ca.__version__}[lib]
        if have != version:
            raise SystemExit(f"make derive needs {lib}=={version} (found {have}): "
                             "generated files would not be reproducible")
    out.mkdir(parents=True, exist_ok=True)
    clock = Clock()
    print(f"deriving into {out}")
    artefacts: dict[str, bytes] = {}
    functions = []
    for knee in GEOMETRIES:
        for flexor in FLEXORS:
            variant = Variant(knee, flexor)
            clock.step(f"{variant.name}: SymPy derivation (geometry, muscles, S, B, a1, a2, "
                       f"activations, eigenvalues, kinematics)")
            fns = [casadi_function(p) for p in (variant.prepare, variant.sample,
                                                variant.kinematics)]
            dynamics = dynamics_function(variant, fns[1])
            variational = variational_functions(dynamics)
            clock.step(f"{variant.name}: SymPy -> CasADi SX ({fns[1].n_instructions()} "
                       f"instructions per sample, {dynamics.n_instructions()} for Eq. 10)")
            conds = latex.conditions(variant)
            artefacts[f"{variant.name}.tex"] = latex.document(variant,
                                                              conds["display"]).encode()
            artefacts[f"{variant.name}.json"] = (json.dumps(
                metadata(variant, *fns, dynamics, variational, conds), indent=1) + "\n").encode()
            clock.step(f"{variant.name}: LaTeX and metadata")
            functions += fns + [dynamics] + variational
            artefacts[f"{variant.name}.c"] = _c_code(variant.name, fns)
            artefacts[f"{variant.name}_vector.c"] = block_source(fns[1:]).encode()
            artefacts[f"{dynamics.name()}.c"] = _c_code(dynamics.name(),
                                                        with_derivatives(dynamics))
            artefacts[f"{variant.name}_variational.c"] = _c_code(f"{variant.name}_variational",
                                                                 variational)
    artefacts["names.json"] = (json.dumps(names.vocabulary(), indent=1) + "\n").encode()
    leg_press = legpress.functions()
    artefacts[f"{legpress.NAME}.json"] = (json.dumps(
        {"kernel": legpress.NAME, **legpress.metadata(leg_press)}, indent=1) + "\n").encode()
    functions += leg_press
    clock.step(f"leg press: SymPy derivation and CasADi SX "
               f"({leg_press[1].n_instructions()} instructions for the dynamics)")
    for fn in functions:
        artefacts[f"{fn.name()}.casadi"] = fn.serialize().encode()
    clock.step(f"C code generation and .casadi files ({len(functions)} functions)")
    for name, data in sorted(artefacts.items()):
        _write(out / name, data)
    for stale in out.iterdir():  # artefacts of variants or kernels that no longer exist
        if stale.suffix in (".c", ".casadi", ".json", ".tex") and stale.name not in artefacts \
                and stale.name != "manifest.json":
            stale.unlink()
    sources = sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)
    manifest = {
        "versions": {"sympy": sp.__version__, "casadi": ca.__version__,
                     "python": platform.python_version()},
        "sources": {str(p.relative_to(ROOT.parent)): _sha(p.read_bytes()) for p in sources},
        "artefacts": {name: _sha(data) for name, data in sorted(artefacts.items())},
    }
    _write(out / "manifest.json", (json.dumps(manifest, indent=1) + "\n").encode())
    clock.step("wrote artefacts and manifest.json")
    print(f"done in {time.perf_counter() - clock.t0:.1f} s")
    return manifest


if __name__ == "__main__":
    derive(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "generated")
