"""Parameter files (TOML or JSON) with the documented parameter names.

Either a flat mapping of parameter names to numbers, or (what ``write_params`` writes)::

    # kneestab parameters
    [model]                 # optional: the variant the values were made for
    knee = "hinge"
    flexor = "mono"

    [parameters]
    fiso_e = 18000.0        # N
    vmax_e = 0.8            # m/s

    [legpress]              # optional: leg-press-only parameters (e.g. from kneestab fit)
    activation_rate = 7.0   # 1/s

    [provenance]            # optional, free-form: what made the file (e.g. a fit)
    source = "kneestab fit"
    converged = true        # false: read_params warns (ParameterFileWarning)
    held = []               # parameters the fit did not estimate: read_params warns

Names are checked against the parameters of the model variants and of the leg-press model;
values are range-checked by ``Model``. Knee-bend analyses ignore leg-press-only names.
"""
from __future__ import annotations

import json
import math
import tomllib
import warnings
from pathlib import Path

from kneestab._files import atomic_write_bytes, atomic_write_text, jsonable
from kneestab._validate import suggestion
from kneestab.errors import ParameterError, ParameterFileWarning

SECTIONS = ("model", "parameters", "legpress", "provenance")


def _load(path: Path) -> dict:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {path}: {exc.strerror}") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(raw)
        elif path.suffix.lower() == ".toml":
            data = tomllib.loads(raw.decode())
        else:
            raise ParameterError(f"parameter file {path}: use a .toml or .json file")
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, TOMLDecodeError
        raise ParameterError(f"parameter file {path} is not valid "
                             f"{path.suffix.lstrip('.').upper()}: {exc}") from None
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file {path} must hold a mapping of names to values")
    return data


def read_params(path, known=None) -> tuple[dict[str, float], dict]:
    """``(parameters, model)`` from a parameter file: the name -> value mapping and the
    optional ``[model]`` table (knee, flexor). ``known``: the accepted names (default: every
    parameter of any variant). A ``ParameterFileWarning`` says when [provenance] records a
    fit that did not converge or held parameters at their start values."""
    path = Path(path)
    data = _load(path)
    structured = any(key in data for key in SECTIONS)
    values = data.get("parameters", {}) if structured else data
    model = data.get("model", {}) if structured else {}
    extra = data.get("legpress", {}) if structured else {}
    provenance = data.get("provenance", {}) if structured else {}
    for section, table in (("legpress", extra), ("provenance", provenance)):
        if not isinstance(table, dict):
            raise ParameterError(f"parameter file {path}: [{section}] must be a table")
    values = {**values, **extra} if isinstance(values, dict) else values
    if structured and (extra := [k for k in data if k not in SECTIONS]):
        raise ParameterError(f"parameter file {path}: unknown section(s) {', '.join(extra)}; "
                             f"expected {', '.join(SECTIONS)}")
    if not isinstance(values, dict) or not isinstance(model, dict):
        raise ParameterError(f"parameter file {path}: [parameters] and [model] must be tables")
    known = set(known) if known is not None else all_parameter_names()
    out = {}
    for name, value in values.items():
        if name not in known:
            raise ParameterError(f"parameter file {path}: unknown parameter {name!r}"
                                 f"{suggestion(name, sorted(known))}")
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise ParameterError(f"parameter file {path}: {name} must be a finite number, "
                                 f"got {value!r}")
        out[name] = float(value)
    for key in model:
        if key not in ("knee", "flexor"):
            raise ParameterError(f"parameter file {path}: [model] accepts knee and flexor, "
                                 f"not {key!r}")
    made_by = provenance.get("source", "a fit")
    if provenance.get("converged") is False:
        warnings.warn(f"parameter file {path} comes from a fit that did not converge "
                      f"({made_by}): its values are not a solution; refit (e.g. with more "
                      "iterations) before using them", ParameterFileWarning, stacklevel=2)
    held = provenance.get("held")
    if isinstance(held, list) and held:
        warnings.warn(f"parameter file {path}: {', '.join(map(str, held))} were not estimated "
                      f"by the fit ({made_by}; its trials carry no information on them) but "
                      "held at their start values", ParameterFileWarning, stacklevel=2)
    return out, dict(model)


def write_params(path, params: dict, *, knee: str | None = None, flexor: str | None = None,
                 legpress: dict | None = None, provenance: dict | None = None,
                 comment: str | None = None) -> Path:
    """Write a parameter file atomically (.toml or .json by the suffix); ``comment`` lines
    head a TOML file (JSON has no comments: say it in ``provenance`` too), and each value of
    a TOML file carries its unit as a comment (:func:`with_unit_comments`)."""
    path = Path(path)
    data = {}
    if knee or flexor:
        data["model"] = {k: v for k, v in (("knee", knee), ("flexor", flexor)) if v}
    data["parameters"] = {k: float(v) for k, v in params.items()}
    if legpress:
        data["legpress"] = {k: float(v) for k, v in legpress.items()}
    if provenance:
        data["provenance"] = jsonable(provenance)
    if path.suffix.lower() == ".json":
        return atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")
    if path.suffix.lower() != ".toml":
        raise ParameterError(f"parameter file {path}: use a .toml or .json file")
    import tomli_w
    lines = ["kneestab parameters", *(comment or "").splitlines()]
    head = "".join(f"# {line}\n" for line in lines)
    body = with_unit_comments(tomli_w.dumps(data), parameter_units())
    return atomic_write_bytes(path, (head + body).encode())


def with_unit_comments(toml: str, units: dict[str, str]) -> str:
    """``toml`` with each value of [parameters] and [legpress], and each ``ci_<name>``
    interval of [provenance], followed by its unit as a comment (``fiso_e = 3000.0  # N``;
    dimensionless values: ``# 1``). Comments change nothing a TOML reader reads."""
    out, section = [], None
    for line in toml.splitlines():
        if line.startswith("["):
            section = line.strip("[] ")
        key, sep, _ = line.partition(" = ")
        name = key[3:] if section == "provenance" and key.startswith("ci_") else key
        if sep and section in ("parameters", "legpress", "provenance") \
                and (section != "provenance" or name != key) and units.get(name):
            line = f"{line}  # {units[name]}"
        out.append(line)
    return "\n".join(out) + "\n"


def parameter_units() -> dict[str, str]:
    """name -> unit of every parameter of the model variants and of the leg-press model
    (from the generated metadata; "1" for dimensionless)."""
    from kneestab.kernels import artefacts
    metas = [*artefacts().variants.values(),
             artefacts().kernels.get("legpress", {"parameters": []})]
    return {p["name"]: p["unit"] for meta in metas for p in meta["parameters"]}


def all_parameter_names() -> set[str]:
    """Parameters of every model variant and of the leg-press model."""
    return model_parameter_names() | legpress_only_names()


def model_parameter_names() -> set[str]:
    """Parameters of any knee-bend model variant."""
    from kneestab.kernels import artefacts
    return {p["name"] for meta in artefacts().variants.values()
            for p in meta["parameters"]}


def legpress_only_names() -> set[str]:
    """Leg-press parameters no knee-bend model has (activation_rate, load, ...)."""
    from kneestab.kernels import artefacts
    meta = artefacts().kernels.get("legpress", {"parameters": []})
    return {p["name"] for p in meta["parameters"]} - model_parameter_names()
