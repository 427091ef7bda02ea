"""The study file of ``kneestab explore``: what to vary, how, and what to measure.

A TOML file (README: Exploring the parameter space)::

    name = "tier A"
    variants = ["hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi"]   # the default: all four
    method = "sobol"        # sobol | lhs (scipy.stats.qmc), sobol_indices | morris (SALib),
                            # optimise (scipy.optimize.differential_evolution)
    sets = 4096             # parameter sets (sobol_indices: base sets N, N (2D + 2) run)
    seed = 1
    samples = 200           # samples per cycle of the knee bend
    chunk = 256             # parameter sets per task
    tier = "A"              # the plausibility tier the report's statistics are over

    [parameters]            # the box's coordinates and model parameters
    box = true              # start from every coordinate of the tier-A box (the default)
    fiso_e = [15000, 25000]                 # absolute, the parameter's unit (SI)
    rho_e = {relative = [0.8, 1.2]}         # times the default
    flexion_opt_e = {degrees = [40, 100]}   # an angle in degrees
    lo = 0.45                               # fixed

    [trajectory]            # top_flexion, peak_to_peak, frequency, as parameters
    frequency = [1.2, 1.5]

    [metrics]
    floquet = true          # Floquet spectral radius of the whole-cycle candidates
    zero_margin = true      # also the paper's exact minimum, stiffness margin k = 0

    [optimise]              # method = "optimise"
    variant = "mcr_bi"
    tier = "B"
    maxiter = 40
    popsize = 12

    [scheduler]             # used only with `kneestab explore --scheduler` (no address)
    address = "tls://head-node:8786"
    tls_ca_file = "certs/ca.pem"            # relative to the study file
    tls_client_cert = "certs/client.pem"
    tls_client_key = "certs/client-key.pem" # unless the key is inside the certificate file

The ``[scheduler]`` table says where and how to connect, not what to compute: it is not part
of the study's digest or of the store's study.json, and kneestab connects to its address only
when the command line asks (``--scheduler`` with no address), since a scheduler is trusted
code execution in both directions (``kneestab.studies.explore.run``).

Everything is checked before any work: unknown names (with "did you mean"), empty or inverted
ranges, ranges outside a parameter's domain, and a box in which some variant's geometry is
impossible at every one of a few hundred quasi-random points.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from kneestab._validate import known_name
from kneestab.core import Model
from kneestab.core import parameter_space as space
from kneestab.core.model import variant_metadata
from kneestab.errors import InputError, ParameterError
from kneestab.kernels import artefacts

#: the variants a study may ask for, and the four of the paper's headline
PAPER_VARIANTS = ("hinge_mono", "hinge_bi", "mcr_mono", "mcr_bi")
METHODS = ("sobol", "lhs", "sobol_indices", "morris", "optimise")
TIERS = ("A", "B", "C")
#: points tried per variant before any work, to refuse a box impossible everywhere
PROBE_POINTS = 256
_TOP_KEYS = ("name", "variants", "method", "sets", "seed", "samples", "chunk", "tier",
             "stiffness_margin", "morris_levels", "parameters", "trajectory", "metrics",
             "optimise", "scheduler")
#: the certificate options of a TLS connection to the scheduler (distributed.Security's
#: names, also the keys of the [scheduler] table and ``run.remote``'s arguments)
TLS_OPTIONS = ("tls_ca_file", "tls_client_cert", "tls_client_key")
#: the keys of the [scheduler] table
SCHEDULER_KEYS = ("address", *TLS_OPTIONS)


class StudyError(InputError):
    """A study file that cannot be run (the message names the key and the fix)."""


@dataclass(frozen=True)
class Range:
    """One varied (``low < high``) or fixed (``low == high``) coordinate, SI."""
    name: str
    low: float
    high: float
    kind: str      # "box" (a parameter-space coordinate) or "parameter" (a model parameter)

    @property
    def fixed(self) -> bool:
        return self.low == self.high


@dataclass(frozen=True)
class Optimise:
    """The ``[optimise]`` table: the variant, the tier to stay inside, DE's budget."""
    variant: str = "mcr_bi"
    tier: str = "B"
    maxiter: int = 40
    popsize: int = 12


@dataclass(frozen=True)
class SchedulerTable:
    """The study file's ``[scheduler]`` table: an address (or None) and the TLS certificate
    files (absolute paths; None where not given)."""
    address: str | None = None
    tls_ca_file: str | None = None
    tls_client_cert: str | None = None
    tls_client_key: str | None = None

    @property
    def tls(self) -> dict[str, str]:
        """The certificate files given, as ``remote``'s keyword arguments."""
        return {k: v for k, v in asdict(self).items() if k != "address" and v is not None}


@dataclass(frozen=True)
class Study:
    """A checked study (``read_study``); ``ranges`` in sampling order."""
    name: str
    variants: tuple[str, ...]
    method: str
    sets: int
    seed: int
    samples: int
    chunk: int
    tier: str
    ranges: tuple[Range, ...]
    floquet: bool = False
    zero_margin: bool = False
    stiffness_margin: float | None = None
    morris_levels: int = 4
    optimise: Optimise = field(default_factory=Optimise)
    #: where to run it (not what: not in ``to_dict`` nor in the digest)
    scheduler: SchedulerTable | None = field(default=None, compare=False)

    @property
    def varied(self) -> tuple[Range, ...]:
        return tuple(r for r in self.ranges if not r.fixed)

    @property
    def fixed(self) -> dict[str, float]:
        return {r.name: r.low for r in self.ranges if r.fixed}

    def to_dict(self) -> dict:
        """JSON-ready, the input of ``study_from_dict`` (round trip; without the
        ``[scheduler]`` table, which says where to run, not what)."""
        out = asdict(self)
        out.pop("scheduler")
        return out

    @property
    def digest(self) -> str:
        """SHA-256 of what decides the rows (not the chunk size's effect on tasks: rows are
        the same for any chunk, but a store is split by it, so it is included)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()

    def points(self, unit: np.ndarray) -> list[dict[str, float]]:
        """Parameter sets (coordinate name -> SI value) of rows of the unit cube."""
        varied = self.varied
        lows = np.array([r.low for r in varied])
        widths = np.array([r.high - r.low for r in varied])
        values = lows + unit * widths
        fixed = self.fixed
        return [{**fixed, **{r.name: float(v) for r, v in zip(varied, row)}}
                for row in values]


def read_study(path) -> Study:
    """The study file at ``path``, checked (``StudyError`` naming the key and the fix)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError(f"cannot read study file {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise StudyError(f"study file {path} is not UTF-8 text (a TOML file is)") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"study file {path} is not valid TOML: {exc}") from None
    try:
        return study_from_dict(data, base=path.parent)
    except StudyError as exc:
        raise StudyError(f"study file {path}: {exc}") from None


def _integer(data: dict, key: str, default: int, low: int, high: int) -> int:
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise StudyError(f"{key} = {value!r} must be an integer ({low}-{high})")
    if not low <= value <= high:
        raise StudyError(f"{key} = {value} must be between {low} and {high}")
    return value


def _choice(value, options, key: str) -> str:
    if not isinstance(value, str):
        raise StudyError(f"{key} = {value!r} must be one of {', '.join(options)}")
    try:
        known_name(value, options, key, error=StudyError)
    except InputError as exc:
        raise StudyError(str(exc)) from None
    return value


def study_from_dict(data: dict, base=None) -> Study:
    """A ``Study`` from the parsed TOML (or ``Study.to_dict()``), checked; ``base``: the
    folder relative certificate paths of ``[scheduler]`` start from (default: the current
    one)."""
    if not isinstance(data, dict):
        raise StudyError("a study is a table of keys")
    if "ranges" in data:   # Study.to_dict(): the checked form
        ranges = tuple(Range(**r) for r in data["ranges"])
        rest = {k: v for k, v in data.items() if k not in ("ranges", "optimise")}
        return Study(ranges=ranges, optimise=Optimise(**data["optimise"]),
                     **{**rest, "variants": tuple(rest["variants"])})
    for key in data:
        try:
            known_name(key, _TOP_KEYS, "study key", error=StudyError)
        except InputError as exc:
            raise StudyError(str(exc)) from None
    variants = data.get("variants", list(PAPER_VARIANTS))
    if isinstance(variants, str):
        variants = [variants]
    if not isinstance(variants, list) or not variants:
        raise StudyError("variants must be a non-empty list, e.g. ['mcr_bi', 'hinge_mono']")
    names = artefacts().names
    known = [f"{k}_{f}" for k in names["knees"] for f in names["flexors"]]
    variants = tuple(_choice(v, known, "variant") for v in variants)
    if len(set(variants)) != len(variants):
        raise StudyError(f"variants lists one twice: {list(variants)}")
    method = _choice(data.get("method", "sobol"), METHODS, "method")
    tier = _choice(data.get("tier", "A"), TIERS, "tier")
    sets = _integer(data, "sets", 1024, 1, 10**8)
    seed = _integer(data, "seed", 0, 0, 2**63 - 1)
    samples = _integer(data, "samples", 200, 16, 100_000)
    chunk = _integer(data, "chunk", 256, 1, 10**6)
    levels = _integer(data, "morris_levels", 4, 2, 100)
    metrics = data.get("metrics", {})
    if not isinstance(metrics, dict):
        raise StudyError("[metrics] must be a table")
    for key in metrics:
        if key not in ("floquet", "zero_margin"):
            raise StudyError(f"unknown metric option {key!r}: [metrics] has only "
                             "floquet = true|false and zero_margin = true|false")
    floquet, zero_margin = metrics.get("floquet", False), metrics.get("zero_margin", False)
    for key, value in (("floquet", floquet), ("zero_margin", zero_margin)):
        if not isinstance(value, bool):
            raise StudyError(f"[metrics] {key} = {value!r} must be true or false")
    margin = data.get("stiffness_margin")
    if margin is not None:
        if isinstance(margin, bool) or not isinstance(margin, int | float) or \
                not math.isfinite(margin) or margin < 0:
            raise StudyError(f"stiffness_margin = {margin!r} must be a number >= 0 (N/m)")
        margin = float(margin)
    optimise = _optimise(data.get("optimise", {}), variants)
    scheduler = _scheduler(data["scheduler"], base) if "scheduler" in data else None
    ranges = _ranges(data.get("parameters", {}), data.get("trajectory", {}), variants)
    study = Study(name=str(data.get("name", "study")), variants=variants, method=method,
                  sets=sets, seed=seed, samples=samples, chunk=chunk, tier=tier,
                  ranges=ranges, floquet=floquet, zero_margin=zero_margin,
                  stiffness_margin=margin,
                  morris_levels=levels, optimise=optimise, scheduler=scheduler)
    if not study.varied:
        raise StudyError("nothing is varied: give at least one [parameters] or [trajectory] "
                         "range [low, high] (or box = true)")
    if method == "sobol_indices" and sets & (sets - 1):
        raise StudyError(f"sets = {sets}: Saltelli's scheme for Sobol indices needs a power "
                         f"of 2 base sets (e.g. {2 ** round(math.log2(sets))})")
    probe_geometry(study)
    return study


def _scheduler(data, base) -> SchedulerTable:
    """The ``[scheduler]`` table, checked: known keys, text values, readable certificate
    files, and an address and certificates that go together (``run.remote``'s rules)."""
    if not isinstance(data, dict):
        raise StudyError("[scheduler] must be a table: address = \"tls://host:8786\", "
                         "tls_ca_file, tls_client_cert, tls_client_key")
    for key, value in data.items():
        if key not in SCHEDULER_KEYS:
            raise StudyError(_unknown(key, SCHEDULER_KEYS, "[scheduler] key"))
        if not isinstance(value, str) or not value.strip():
            raise StudyError(f"[scheduler] {key} = {value!r} must be text (an address or a "
                             "file)")
    files = {}
    for key in TLS_OPTIONS:
        if key in data:
            path = Path(data[key]).expanduser()
            path = path if path.is_absolute() else Path(base or ".") / path
            if not path.is_file():
                raise StudyError(f"[scheduler] {key} = {data[key]!r}: no such file "
                                 f"({path})")
            files[key] = str(path.resolve())
    table = SchedulerTable(address=data.get("address"), **files)
    if table.tls and not {"tls_ca_file", "tls_client_cert"} <= set(table.tls):
        raise StudyError("[scheduler]: TLS needs tls_ca_file and tls_client_cert (and "
                         "tls_client_key unless the key is inside the certificate file)")
    if table.address is not None:
        from kneestab.studies.explore.run import remote
        try:
            remote(table.address, **table.tls)
        except InputError as exc:
            raise StudyError(f"[scheduler]: {exc}") from None
    return table


def _optimise(data, variants) -> Optimise:
    if not isinstance(data, dict):
        raise StudyError("[optimise] must be a table")
    defaults = Optimise()
    for key in data:
        if key not in asdict(defaults):
            raise StudyError(f"unknown [optimise] key {key!r}: variant, tier, maxiter, popsize")
    variant = data.get("variant", defaults.variant if defaults.variant in variants
                       else variants[0])
    variant = _choice(variant, variants, "[optimise] variant (one of the study's variants)")
    return Optimise(variant=variant,
                    tier=_choice(data.get("tier", defaults.tier), TIERS, "[optimise] tier"),
                    maxiter=_integer(data, "maxiter", defaults.maxiter, 1, 10**5),
                    popsize=_integer(data, "popsize", defaults.popsize, 2, 10**4))


@functools.cache
def _parameter_names(knee: str, flexor: str) -> frozenset[str]:
    return frozenset(p["name"] for p in variant_metadata(knee, flexor)["parameters"])


def _variant_parameters(variants) -> dict[str, object]:
    """Model parameter name -> ParameterInfo over the study's variants."""
    out = {}
    for v in variants:
        knee, flexor = v.split("_", 1)
        out.update(Model(knee=knee, flexor=flexor).parameter_info)
    return out


def _ranges(parameters, trajectory, variants) -> tuple[Range, ...]:
    for table, name in ((parameters, "[parameters]"), (trajectory, "[trajectory]")):
        if not isinstance(table, dict):
            raise StudyError(f"{name} must be a table of name = range")
    parameters = dict(parameters)
    box = parameters.pop("box", True)
    if not isinstance(box, bool):
        raise StudyError(f"[parameters] box = {box!r} must be true (start from the whole "
                         "tier-A box) or false (only the ranges given)")
    info = _variant_parameters(variants)
    knees_flexors = [v.split("_", 1) for v in variants]
    coordinates = {c.name: c for c in space.BOX.values()
                   if any(c.applies_to(k, f) for k, f in knees_flexors)}
    chosen: dict[str, Range] = {}
    if box:
        chosen = {n: Range(n, c.low, c.high, "box") for n, c in coordinates.items()}
    given = [(n, v, "[parameters]") for n, v in parameters.items()]
    given += [(n, v, "[trajectory]") for n, v in trajectory.items()]
    trajectory_names = [c.name for c in space.BOX.values() if c.kind == "trajectory"]
    for name, value, table in given:
        if table == "[trajectory]":
            if name not in trajectory_names:
                raise StudyError(_unknown(name, trajectory_names, "[trajectory] quantity"))
        elif name in trajectory_names:
            raise StudyError(f"{name} is a property of the knee bend: give it under "
                             "[trajectory]")
        if name in coordinates:
            c = coordinates[name]
            low, high = _range(name, value, c.default, c.unit)
            if not (c.kind == "ratio" and name.startswith("rho")) or high < 0.25:
                chosen[name] = Range(name, low, high, "box")
            else:
                raise StudyError(f"{name} = [{low:g}, {high:g}]: the power ratio must stay "
                                 "below 1/4 (pmax < fiso vmax / 4, Hill's curve)")
        elif name in info:
            derived = [c.name for c in coordinates.values() if c.of == name]
            if derived and (box or derived[0] in parameters):
                raise StudyError(f"{name} is sampled through {derived[0]} (the box's "
                                 f"{coordinates[derived[0]].description}); give "
                                 f"{derived[0]} a range, or set box = false and give "
                                 f"{name} without {derived[0]}")
            p = info[name]
            low, high = _range(name, value, p.default, p.unit)
            for x in (low, high):
                if p.domain == "positive" and not x > 0 or \
                        p.domain == "nonnegative" and not x >= 0:
                    raise StudyError(f"{name} = [{low:g}, {high:g}] {p.unit}: {name} must be "
                                     f"{p.domain}")
            chosen[name] = Range(name, low, high, "parameter")
        else:
            raise StudyError(_unknown(name, list(dict.fromkeys([*coordinates, *info])),
                                      f"parameter of {', '.join(variants)}"))
    return tuple(chosen.values())


def _unknown(name, known, what) -> str:
    try:
        known_name(name, known, what, error=StudyError)
    except InputError as exc:
        return str(exc)
    return f"unknown {what} {name!r}"


def _range(name: str, value, default: float, unit: str) -> tuple[float, float]:
    """(low, high) in SI from a number, [low, high], {relative = [a, b]} or {degrees = ...}."""
    how = "absolute"
    if isinstance(value, dict):
        if len(value) != 1 or next(iter(value)) not in ("relative", "degrees"):
            raise StudyError(f"{name} = {value!r}: a table range is {{relative = [a, b]}} "
                             "(times the default) or {degrees = [a, b]} (an angle)")
        how, value = next(iter(value.items()))
        if how == "degrees" and unit != "rad":
            raise StudyError(f"{name} is not an angle (unit {unit}): give it without degrees")
    if isinstance(value, bool):
        raise StudyError(f"{name} = {value!r} is not a number or range")
    if isinstance(value, int | float):
        value = [value, value]
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in value)):
        raise StudyError(f"{name} = {value!r}: a range is [low, high] (two numbers)")
    low, high = (float(x) for x in value)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise StudyError(f"{name} = [{low}, {high}] must be finite")
    if low > high:
        raise StudyError(f"{name} = [{low:g}, {high:g}] is empty: low > high (swap them)")
    scale = {"absolute": 1.0, "relative": default, "degrees": math.pi / 180}[how]
    low, high = low * scale, high * scale
    return (min(low, high), max(low, high))


def probe_geometry(study: Study) -> None:
    """``StudyError`` if some variant's parameters are impossible at every one of
    ``PROBE_POINTS`` quasi-random points of the study's box (``with_params`` raises), naming
    the variant and the reason the first point gave."""
    unit = qmc.Sobol(len(study.varied), seed=12345).random(PROBE_POINTS)
    points = study.points(unit)
    for variant in study.variants:
        knee, flexor = variant.split("_", 1)
        model = Model(knee=knee, flexor=flexor)
        first = None
        for point in points:
            try:
                model.with_params(**changes_for(study, point, knee, flexor))
                break
            except ParameterError as exc:
                first = first or str(exc)
        else:
            raise StudyError(f"the parameters make the {variant} geometry impossible at all "
                             f"{PROBE_POINTS} points tried (e.g. {first}); narrow the ranges")


def changes_for(study: Study, point: dict, knee: str, flexor: str) -> dict[str, float]:
    """``with_params`` changes of one variant at one point: the box's coordinates turned into
    parameters, the plain model parameters the variant has, and the study's margin."""
    box = {n: v for n, v in point.items() if n in space.BOX}
    out = space.parameters_for(box, knee, flexor)
    has = _parameter_names(knee, flexor)
    for r in study.ranges:
        if r.kind == "parameter" and r.name in point and r.name in has:
            out[r.name] = point[r.name]
    if study.stiffness_margin is not None:
        out["stiffness_margin"] = study.stiffness_margin
    return out
