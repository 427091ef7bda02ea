"""``Model``: one variant (knee geometry x flexor) with one parameter set."""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from kneestab._validate import (
    arrays_1d,
    bounded,
    finite,
    in_domain,
    increasing,
    known_name,
    positive,
    vector,
)
from kneestab.core.many import ManyResults
from kneestab.core.parameter_space import plausible_range
from kneestab.core.plausibility import Plausibility
from kneestab.core.plausibility import plausibility as knee_plausibility
from kneestab.core.result import Result
from kneestab.errors import InputError, KernelError, ParameterError, RangeError
from kneestab.kernels import artefacts, backend_for, threads_for

#: |X(q) - X| / X_max accepted after the in-kernel Newton inversion, times max(1, X_max/X).
#: Newton converges to a few ulp (the tests check it), but X(q) is rounded to ~eps*(lo+lu)
#: whatever X is (so not in metres: a 10 km leg rounds to ~1e-12 m), and the knee angle taken
#: from X near the folded hinge (X -> 0) to ~eps*(lo+lu)/X.
NEWTON_TOLERANCE = 1e-12
#: a NaN of the geometry within this fraction of the range's width from one of its ends is
#: the degenerate end itself (e.g. the fully folded hinge knee), reported as a RangeError
RANGE_END_MARGIN = 1e-6
#: |value| bounds of evaluate's inputs: (unit, bound, what the bound is). No measured knee bend
#: comes near them, and inside them the kernels' squares and products of forces and velocities
#: stay far from float64's overflow (FG = 1e154 N overflowed the eigenvalues; 1e308 N gave
#: NaN in a2 at X = 0.4 and inf at X = 0.7)
INPUT_BOUNDS = {"V": ("m/s", 1e6, "1000 km/s"),
                "FG": ("N", 1e12, "the weight of 100 million tonnes"),
                "Ee": ("", 1e6, "a million times full activation"),
                "Ef": ("", 1e6, "a million times full activation")}
#: samples per sample-kernel call of evaluate_many (sets x samples): 2^18 x 39 outputs are 80 MB
MANY_SAMPLES_PER_CALL = 2 ** 18
#: a prepare call costs about as much as this many samples (for the thread count)
PREPARE_COST = 10
#: a parameter more than this factor larger than the largest default of its unit (0.43 m,
#: 18 kN, 1 m/s, ...), or a positive one with a unit this factor smaller, is no leg's; beyond
#: it the kernels overflow or underflow (fiso_e = 1e300 N or pmax_e = 1e-200 W: the Hill
#: curve's slope at v = 0, about fiso^2 / pmax, or its constant b = pmax / fiso squared
#: leaves float64, NaN in S; a hinge flexor path of kof, kuf = 4e-297 m: NaN in Gf). Positive
#: ratios may be tiny: hip_knee_ratio -> 0 is the monoarticular flexor.
PARAMETER_FACTOR = 1e6
@dataclass(frozen=True)
class ParameterInfo:
    """A model parameter as the derivations describe it (generated metadata)."""
    name: str
    default: float
    unit: str
    description: str
    source: str
    domain: str           # "positive", "nonnegative" or "real"
    knee_internal: bool   # scaled by scaled_to_knee_depth


_INFO: dict[str, dict[str, ParameterInfo]] = {}  # per variant, built once
_SCALES: dict[str, dict[str, float]] = {}        # per variant: unit -> largest |default|


def _variant_info(meta: dict) -> dict[str, ParameterInfo]:
    if meta["variant"] not in _INFO:
        info = {p["name"]: ParameterInfo(**p) for p in meta["parameters"]}
        scales: dict[str, float] = {}
        for p in info.values():
            scales[p.unit] = max(scales.get(p.unit, 0.0), abs(p.default))
        _INFO[meta["variant"]], _SCALES[meta["variant"]] = info, scales
    return _INFO[meta["variant"]]


def __getattr__(name: str):
    """``KNEES`` and ``FLEXORS``, from the generated vocabulary on first use ("bi" is the
    paper's biarticular approximation, "bi_geometric" the path it approximates)."""
    if name in ("KNEES", "FLEXORS"):
        return tuple(artefacts().names[name.lower()])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def variant_metadata(knee: str, flexor: str) -> dict:
    """The generated metadata of one variant (parameters, kernels, outputs, LaTeX)."""
    art = artefacts()
    known_name(knee, art.names["knees"], "knee")
    known_name(flexor, art.names["flexors"], "flexor")
    return art.variants[f"{knee}_{flexor}"]


class Model:
    """A knee-bend model (Wagner & Blickhan 2003, Eq. 1-16): ``Model(knee="hinge", flexor="mono")``.

    Parameters are SI (lengths m, forces N, angles rad); ``Model.parameter_info`` lists
    unit, default and source of each. ``with_params(**changes)`` returns a new model.
    """

    def __init__(self, knee: str = "hinge", flexor: str = "mono", **params: float):
        self.knee, self.flexor = knee, flexor
        self._meta = variant_metadata(knee, flexor)
        self.variant = self._meta["variant"]
        self._info = _variant_info(self._meta)
        values = {name: info.default for name, info in self._info.items()}
        self._set(values, params)

    def _set(self, values: dict, changes: dict) -> None:
        """Check ``changes`` only (``values`` are valid already) and run the prepare kernel."""
        changes = self.checked_parameters(changes)
        values.update(changes)
        self._values = values
        self._vector = np.fromiter(values.values(), dtype=np.float64, count=len(values))
        self._vector.flags.writeable = False
        self._derived, self._range = self._prepare(changes)
        self._derived.flags.writeable = False

    # --- parameters ------------------------------------------------------------------------
    @property
    def params(self):
        """Read-only mapping name -> value."""
        return MappingProxyType(self._values)

    @property
    def parameter_info(self):
        """name -> ParameterInfo(default, unit, description, source)."""
        return MappingProxyType(self._info)

    @property
    def parameter_vector(self) -> np.ndarray:
        """The parameters in the kernels' input order (read-only float64 array)."""
        return self._vector

    @property
    def derived_values(self) -> np.ndarray:
        """The prepare kernel's parameter-only quantities, the kernels' second fixed input
        (read-only)."""
        return self._derived

    @property
    def metadata(self):
        """The variant's generated metadata (read-only mapping): kernel names, inputs and
        outputs, the prepare layout, parameter constraints, the valid range."""
        return MappingProxyType(self._meta)

    def with_params(self, **changes: float) -> Model:
        """A new model with some parameters changed (same kernels, no re-derivation)."""
        new = object.__new__(Model)
        new.knee, new.flexor, new._meta, new.variant, new._info = (
            self.knee, self.flexor, self._meta, self.variant, self._info)
        new._set(dict(self._values), changes)
        return new

    def checked_parameters(self, params: dict) -> dict[str, float]:
        """``params`` as floats, each name known to this variant and each value finite and in
        its domain; ``ParameterError`` naming the first that is not."""
        out = {}
        info_of = self._info
        for name, value in params.items():
            info = info_of.get(name)
            if info is None:
                known_name(name, info_of, "parameter",
                           f" for knee={self.knee}, flexor={self.flexor}")
            if type(value) is float and math.isfinite(value):   # the common case, fast
                x = value
            else:
                x = finite(f"parameter {name}", value, ParameterError)
            out[name] = in_domain(name, x, info.domain, info.unit)
        return out

    def _prepare(self, changes: dict):
        prep = self._meta["prepare"]
        out, _ = self._kernels.run(prep["function"], self._vector[:, None], 1, [],
                                        prep["n_out"], 1)
        out = out[:, 0]
        n_derived = len(prep["derived"])
        # the prepare layout: derived quantities, the range ends (X_min, X_max), the checks
        n_range = len(prep["range"])
        checks = out[n_derived + n_range:]
        for value, check in zip(checks, prep["constraints"]):
            if not (value > 0 if check["strict"] else value >= 0):
                values = ", ".join(f"{n}={self._values[n]:g}" for n in check["parameters"])
                raise ParameterError(f"impossible parameters: {check['message']} is violated "
                                     f"({values})")
        # after the constraints, whose messages say more (lo = 1e12: "lo <= 1e6*lu")
        for name in changes:
            self._check_magnitude(name)
        derived = out[:n_derived]
        if not np.all(np.isfinite(derived)):
            bad = [n for n, v in zip(prep["derived"], derived) if not math.isfinite(v)]
            raise ParameterError(f"parameters give non-finite derived quantities {bad}")
        lo, hi = float(out[n_derived]), float(out[n_derived + 1])
        if not lo < hi:  # e.g. a hinge thigh of 1e-41 m: |lo - lu| = lo + lu in floating point
            raise ParameterError(f"impossible parameters: the valid range of X ({lo:g}, {hi:g}) "
                                 f"m is empty ({self._describe_range_parameters()})")
        return derived, (lo, hi)

    def _check_magnitude(self, name: str) -> None:
        """ParameterError if parameter ``name`` is beyond PARAMETER_FACTOR of its unit's scale
        (or, positive with a unit, below it)."""
        value, info = self._values[name], self._info[name]
        scale = _SCALES[self.variant][info.unit] or 1.0
        unit = f" {info.unit}" if info.unit != "1" else ""
        if abs(value) > PARAMETER_FACTOR * scale:
            bound, factor = f"|{name}| <= {PARAMETER_FACTOR * scale:g}{unit}", PARAMETER_FACTOR
        elif info.domain == "positive" and unit and value < scale / PARAMETER_FACTOR:
            bound, factor = f"{name} >= {scale / PARAMETER_FACTOR:g}{unit}", 1 / PARAMETER_FACTOR
        else:
            return
        box = plausible_range(name)
        typical = (f"plausible for a human leg: {box[0]:g}-{box[1]:g}{unit}" if box
                   else f"default {info.default:g}{unit}")
        among = f"the parameters in {info.unit}" if unit else "the dimensionless parameters"
        raise ParameterError(f"parameter {name} = {value:g}{unit} fits no leg: {bound} "
                             f"is accepted (10^{math.log10(factor):g} times the largest default "
                             f"among {among}, a margin that keeps the kernels from overflowing "
                             f"or underflowing); {typical}")

    def _describe_range_parameters(self) -> str:
        return ", ".join(f"{n}={self._values[n]:g}" for n in ("lo", "lu") if n in self._values)

    @property
    def valid_range(self) -> tuple[float, float]:
        """Open interval (X_min, X_max) of leg extension in which the geometry is defined."""
        return self._range

    def scaled_to_knee_depth(self, depth: float) -> Model:
        """A new model with every knee-internal coordinate (ligament attachments, patella,
        tuberosity, flexor insertion; hinge: r, ku, kuf) scaled by depth / reference depth.

        ``reference_knee_depth`` (m) is the anteroposterior knee depth, measured with a
        caliper, that the default geometry stands for.
        """
        depth = positive("knee depth (m)", depth, ParameterError)
        factor = depth / self.reference_knee_depth
        return self.with_params(**{n: self._values[n] * factor
                                   for n, info in self._info.items() if info.knee_internal})

    @property
    def reference_knee_depth(self) -> float:
        """Knee depth (m) the knee-internal defaults stand for."""
        return float(self._meta["reference_knee_depth"])

    def kinematics(self, X) -> dict[str, np.ndarray]:
        """Knee kinematics at leg extensions X (femur frame, SI): ``flexion``, ``icr_x``,
        ``icr_y`` (instantaneous centre of rotation; the hinge's is its centre; ``icr_tibia_x``,
        ``icr_tibia_y`` the same point in the tibia frame), moment arms
        about it of the patellar tendon, the flexor and the ground reaction force
        (``tendon_moment_arm``, ``flexor_moment_arm``, ``grf_moment_arm``), the patella force
        ratio Fpt/Fq (1 for the hinge) and ``effective_extensor_moment_arm`` = ratio x
        tendon arm, so that Ge = effective_extensor_moment_arm / grf_moment_arm; and
        ``newton_residual`` X(q) - X of the inversion, checked like ``evaluate``'s."""
        data = arrays_1d({"X": X})
        self._check_range(data["X"])
        meta = self._meta["kinematics"]
        out, nonfinite = self._kernels.run(meta["function"], [data["X"]], data["X"].size,
                                                [self._vector, self._derived], meta["n_out"],
                                                threads_for(data["X"].size))
        if nonfinite and np.isnan(out).any():  # the count includes infinities
            i = int(np.argmax(np.isnan(out).any(axis=0)))
            self._check_range_end(data["X"], i, "the kinematics")
            raise KernelError(f"kinematics produced NaN at X[{i}]={data['X'][i]:g}")
        out = dict(zip(meta["outputs"], out))
        self._check_newton(out["newton_residual"], data["X"])
        _check_finite(out, data, nonfinite)
        return out

    def plausibility(self, t=None, X=None, V=None, FG=None, *, point=None) -> Plausibility:
        """Is this knee plausible over the bend? Its kinematic quantities (Fpt/Fq at 10 and
        70 deg, the effective extensor arm over 10-45 deg and at 90 deg, the flexor arm
        over 10-90 deg, the extensor's f_l at the top of the bend, the four-bar's ligaments)
        beside their published bands, with a verdict per tier (A: parameters in the box,
        B: and the kinematic bands, C: and f_l at the top >= 0.4): ``core.plausibility``.

        The arguments are ``evaluate``'s trajectory, so ``model.plausibility(*knee_bend())``
        works; only ``X`` is used (its largest value is the top of the bend). Without a
        trajectory: the knee bend of ``point`` if it has trajectory coordinates, else the
        default ``knee_bend()``. ``point``: the coordinates of ``parameter_space`` (tier A
        then checks them too).
        """
        return knee_plausibility(self, X, point)

    @property
    def _kernels(self):
        return backend_for(self.variant)

    @property
    def backend(self) -> str:
        """'compiled' or 'interpreter': what runs this model's kernels."""
        return self._kernels.name

    # --- evaluation --------------------------------------------------------------------------
    def evaluate(self, X, V, FG, Ee=None, Ef=None, t=None) -> Result:
        """Stability analysis along a trajectory (Eq. 1, 10-16).

        ``X`` leg extension (m), ``V`` = dX/dt (m/s, > 0 extending), ``FG`` ground reaction
        force (N): 1-D arrays of one length. Without ``Ee``/``Ef`` the minimal stabilising
        activations are computed (Eq. 15-16 with ``stiffness_margin``); with them, those
        activations are analysed as given. ``t`` (s) is carried into the result.
        """
        arrays = {"X": X, "V": V, "FG": FG}
        if (Ee is None) != (Ef is None):
            raise InputError("give both Ee and Ef (prescribed activations) or neither")
        prescribed = Ee is not None
        if prescribed:
            arrays.update(Ee=Ee, Ef=Ef)
        if t is not None:
            arrays["t"] = t
        data = arrays_1d(arrays)
        n = data["X"].size
        self._check_range(data["X"])
        for name, (unit, bound, meaning) in INPUT_BOUNDS.items():
            if name in data:
                bounded(name, data[name], bound, unit,
                        f"{meaning}, which no knee bend comes near; check the units")
        if "t" in data:
            increasing("t", data["t"])
        zero = np.zeros(1)  # broadcast by the batch loop: no array of zeros
        meta = self._meta["sample"]
        given = {"X": data["X"], "V": data["V"], "FG": data["FG"],
                 "Ee_in": data.get("Ee", zero), "Ef_in": data.get("Ef", zero),
                 "prescribed": np.ones(1) if prescribed else zero}
        fields = [given[name] for name in meta["inputs"]]   # in the kernel's input order
        out, nonfinite = self._kernels.run(meta["function"], fields, n,
                                                [self._vector, self._derived], meta["n_out"],
                                                threads_for(n))
        fields = dict(zip(meta["outputs"], out))
        self._check_output(fields, data["X"], nonfinite)
        _check_finite(fields, data, nonfinite)
        return Result(fields, data, prescribed, self)

    def evaluate_many(self, params, X, V, FG, *, outputs=None) -> ManyResults:
        """``evaluate(X, V, FG)`` (minimal activations, Eq. 1, 10-16) for a table of parameter
        sets: one ``prepare`` call for all sets and one sample-kernel call for all sets and
        samples, on every core.

        ``params``: the table, one row per set: a mapping name -> 1-D array (a dict, a pandas
        DataFrame), a NumPy structured array, or a list of mappings name -> value (one per
        set); parameters it lacks keep this model's values.
        A set the model refuses (a value outside its domain or beyond ``PARAMETER_FACTOR``, a
        violated constraint, X outside its valid range, a kernel failure) is reported in
        ``errors`` with ``with_params``'s or ``evaluate``'s own message and does not stop the
        others. ``X``, ``V``, ``FG``: one trajectory (1-D) for every set, or one per set
        (sets, samples). ``outputs``: the fields to keep (default all 39: 10^4 sets x 200 samples of
        them are 624 MB). Returns ``ManyResults``: each field a (sets, samples) array.
        """
        names, table = self._parameter_table(params)
        data = self._trajectories(X, V, FG, table.shape[0])
        meta = self._meta["sample"]
        keep = list(meta["outputs"]) if outputs is None else list(outputs)
        for name in keep:
            known_name(name, meta["outputs"], "output", " of evaluate_many")
        valid, derived, ranges = self._prepare_many(names, table)
        lo, hi = ranges[:, 0], ranges[:, 1]
        X = data["X"]
        low, high = X.min(axis=-1), X.max(axis=-1)
        valid &= ((low >= lo) & (high <= hi) if self._meta["range"]["closed"]
                  else (low > lo) & (high < hi))
        n, good = X.shape[-1], np.flatnonzero(valid)
        one = X.ndim == 1   # one trajectory for every set
        raw = {name: np.full((table.shape[0], n), np.nan) for name in keep}
        zero = np.zeros(1)
        given = {"X": X, "V": data["V"], "FG": data["FG"], "Ee_in": zero, "Ef_in": zero,
                 "prescribed": zero}
        rows = {name: meta["outputs"].index(name) for name in keep}
        suspect = np.zeros(table.shape[0], dtype=bool)
        per_call = max(1, MANY_SAMPLES_PER_CALL // n)
        buffer = np.empty(meta["n_out"] * n * min(per_call, good.size))
        for start in range(0, good.size, per_call):
            sets = good[start:start + per_call]
            fields = [given[name] if one or given[name].size == 1 else given[name][sets]
                      for name in meta["inputs"]]
            out, nonfinite = self._kernels.run_sets(
                meta["function"], fields, n, sets.size, [table[sets], derived[sets]],
                meta["n_out"], threads_for(n * sets.size), out=buffer)
            out = out.reshape(meta["n_out"], sets.size, n)
            for name, j in rows.items():
                raw[name][sets] = out[j]
            suspect[sets] = self._suspect_sets(out, hi[sets], nonfinite)
        failures: list = [None] * table.shape[0]
        for s in np.flatnonzero(~valid | suspect):   # the single-set checks give the message
            try:
                model = self.with_params(**dict(zip(names, table[s][self._columns(names)])))
                res = model.evaluate(*(data[k] if one else data[k][s] for k in ("X", "V", "FG")))
            except (ParameterError, RangeError, KernelError, InputError) as exc:
                failures[s] = exc
                valid[s] = False
                for values in raw.values():
                    values[s] = np.nan
            else:   # the batch's checks were stricter than the model's own: its result
                columns = res.as_dict()
                for name, values in raw.items():
                    values[s] = columns[name]
                valid[s] = True
        params_out = {name: table[:, i] for i, name in enumerate(self._values)}
        return ManyResults(self, params_out, raw, valid, failures, data)

    def _trajectories(self, X, V, FG, n_sets: int) -> dict[str, np.ndarray]:
        """X, V, FG checked as ``evaluate`` checks them: all 1-D (one trajectory for every
        set) or all (sets, samples)."""
        given = {"X": X, "V": V, "FG": FG}
        dims = {np.ndim(a) for a in given.values()}
        if dims == {1}:
            data = arrays_1d(given)
        elif dims == {2}:
            shape = np.shape(X)
            data = {}
            for name, a in given.items():
                if np.shape(a) != shape:
                    raise InputError(f"evaluate_many: {name} has shape {np.shape(a)}, X {shape}")
                data[name] = vector(name, np.ravel(a)).reshape(shape)
            if shape[0] != n_sets:
                raise InputError(f"evaluate_many: {shape[0]} trajectories (rows of X) for "
                                 f"{n_sets} parameter sets")
        else:
            raise InputError("evaluate_many: X, V and FG must all be 1-D (one trajectory for "
                             "every set) or all 2-D (sets, samples)")
        for name, (unit, bound, meaning) in INPUT_BOUNDS.items():
            if name in data:
                bounded(name, data[name].ravel(), bound, unit,
                        f"{meaning}, which no knee bend comes near; check the units")
        return data

    def _suspect_sets(self, out: np.ndarray, hi: np.ndarray, nonfinite: int) -> np.ndarray:
        """Sets (of out: outputs x sets x samples) that evaluate's checks might refuse: the
        Newton residual beyond its smallest bound, a NaN where no unsolvable sample explains
        it, an inf. They are re-run by evaluate, whose own checks decide."""
        outputs = self._meta["sample"]["outputs"]
        resid = out[outputs.index("newton_residual")]
        odd = ~(np.abs(resid) <= NEWTON_TOLERANCE * hi[:, None]).all(axis=1)
        if nonfinite:
            unsolvable = out[outputs.index("solvable")] == 0
            undefined = self._meta["sample"]["undefined_where_unsolvable"]
            for name, values in zip(outputs, out):
                bad = ~np.isfinite(values)
                if name in undefined:
                    bad &= ~(np.isnan(values) & unsolvable)
                odd |= bad.any(axis=1)
        return odd

    def _columns(self, names: list[str]) -> list[int]:
        order = list(self._values)
        return [order.index(n) for n in names]

    def _parameter_table(self, params) -> tuple[list[str], np.ndarray]:
        """(names given, the (sets, parameters) matrix in the kernels' order); a table that is
        not one (wrong type, ragged, not numbers, unknown names) is an InputError or a
        ParameterError for the whole call."""
        sets = None
        if getattr(getattr(params, "dtype", None), "names", None):
            columns = {name: params[name] for name in params.dtype.names}
        elif hasattr(params, "items"):
            columns = dict(params.items())
        elif isinstance(params, (list, tuple)) and all(hasattr(p, "items") for p in params):
            # one mapping of changes per set; what a set leaves out keeps this model's value
            sets = len(params)
            names = dict.fromkeys(n for p in params for n in p)
            columns = {n: [p.get(n, self._values.get(n, math.nan)) for p in params]
                       for n in names}
        else:
            raise InputError("evaluate_many: params must be a table, a mapping name -> values "
                             f"(a dict, a pandas DataFrame), a structured array or a list of "
                             f"mappings (one per set); got {type(params).__name__}")
        if sets == 0:
            raise InputError("evaluate_many: params is an empty list of parameter sets")
        if not columns and sets:   # sets that change nothing: this model's values
            return [], np.tile(self._vector, (sets, 1))
        if not columns:
            raise InputError("evaluate_many: params has no columns (give at least one "
                             "parameter, e.g. {'fiso_e': [...]})")
        sizes = set()
        for name, values in list(columns.items()):
            known_name(name, self._info, "parameter", f" for knee={self.knee}, "
                       f"flexor={self.flexor}")
            a = np.asarray(values)
            if a.dtype.kind not in "biuf":   # text, objects, complex: not parameter values
                raise InputError(f"evaluate_many: parameter {name} must be real numbers, got "
                                 f"{a.dtype} values")
            a = a.astype(np.float64)
            if a.ndim != 1 or a.size == 0:
                raise InputError(f"evaluate_many: parameter {name} must be a non-empty 1-D "
                                 f"column, got shape {a.shape}")
            columns[name] = a
            sizes.add(a.size)
        if len(sizes) > 1:
            raise InputError(f"evaluate_many: the columns of params differ in length "
                             f"({', '.join(f'{n}: {v.size}' for n, v in columns.items())})")
        names = list(columns)
        table = np.tile(self._vector, (sizes.pop(), 1))
        table[:, self._columns(names)] = np.column_stack([columns[n] for n in names])
        return names, table

    def _prepare_many(self, names: list[str], table: np.ndarray):
        """The prepare kernel on every row of ``table``: (valid, derived, ranges), valid False
        where a single-set ``with_params`` would refuse (its message comes from there)."""
        prep = self._meta["prepare"]
        cols = table[:, self._columns(names)]
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(cols).all(axis=1)
            for i, name in enumerate(names):
                info = self._info[name]
                x = cols[:, i]
                if info.domain == "positive":
                    valid &= x > 0
                elif info.domain == "nonnegative":
                    valid &= x >= 0
                scale = _SCALES[self.variant][info.unit] or 1.0
                valid &= np.abs(x) <= PARAMETER_FACTOR * scale
                if info.domain == "positive" and info.unit != "1":
                    valid &= x >= scale / PARAMETER_FACTOR
        out, _ = self._kernels.run(prep["function"], np.ascontiguousarray(table.T),
                                   table.shape[0], [], prep["n_out"],
                                   threads_for(table.shape[0] * PREPARE_COST))
        n_derived, n_range = len(prep["derived"]), len(prep["range"])
        with np.errstate(invalid="ignore"):
            for row, check in zip(out[n_derived + n_range:], prep["constraints"]):
                valid &= row > 0 if check["strict"] else row >= 0
            derived = np.ascontiguousarray(out[:n_derived].T)
            valid &= np.isfinite(derived).all(axis=1)
            ranges = out[n_derived:n_derived + 2].T
            valid &= ranges[:, 0] < ranges[:, 1]
        return valid, derived, ranges

    def _check_range(self, X: np.ndarray) -> None:
        lo, hi = self._range
        rng = self._meta["range"]  # closed or open interval, from the geometry
        bad = ~(((X >= lo) & (X <= hi)) if rng["closed"] else ((X > lo) & (X < hi)))
        if bad.any():
            i = int(np.argmax(bad))
            left, right = "[]" if rng["closed"] else "()"
            raise RangeError(f"X[{i}] = {float(X[i])!r} m is outside the {self.knee} knee's range "
                             f"{left}{lo:.6g}, {hi:.6g}{right} m ({rng['note']})")

    def _check_range_end(self, X: np.ndarray, i: int, what: str) -> None:
        """RangeError if X[i], where a kernel gave NaN, is the degenerate end of the range."""
        lo, hi = self._range
        if min(X[i] - lo, hi - X[i]) <= RANGE_END_MARGIN * (hi - lo):
            raise RangeError(f"X[{i}] = {X[i]:g} m is too close to the end of the {self.knee} "
                             f"knee's range ({lo:.6g}, {hi:.6g}) m for the kernels: {what} is "
                             "undefined there")

    def _check_newton(self, resid: np.ndarray, X: np.ndarray) -> None:
        """KernelError where |X(q) - X| exceeds the bound of NEWTON_TOLERANCE."""
        hi = self._range[1]
        tight = NEWTON_TOLERANCE * hi
        if resid.size == 0 or (resid.max() <= tight and resid.min() >= -tight):
            return  # inside the bound's smallest value: two reductions, no temporary arrays
        with np.errstate(over="ignore"):  # X a denormal: the bound is inf, as it should be
            bad = ~(np.abs(resid) <= tight * np.maximum(1.0, hi / X))
        if bad.any():
            i = int(np.argmax(bad))
            raise KernelError(f"X(q) inversion did not converge at X[{i}]={X[i]:g} "
                              f"(residual {abs(resid[i]):.3g} m)")

    def _check_output(self, fields: dict, X: np.ndarray, nonfinite: int) -> None:
        self._check_newton(fields["newton_residual"], X)
        if nonfinite == 0:
            return
        undefined_ok = fields["solvable"] == 0
        undefined = self._meta["sample"]["undefined_where_unsolvable"]
        for name, values in fields.items():
            bad = np.isnan(values)
            if name in undefined:
                bad &= ~undefined_ok
            if bad.any():
                i = int(np.argmax(bad))
                self._check_range_end(X, i, name)
                raise KernelError(f"kernel produced NaN in {name} at sample {i} "
                                  f"(X={X[i]:g}); please report this")

    def __repr__(self):
        changed = {k: v for k, v in self._values.items() if v != self._info[k].default}
        extra = "".join(f", {k}={v:g}" for k, v in changed.items())
        return f"Model(knee={self.knee!r}, flexor={self.flexor!r}{extra})"


def _check_finite(fields: dict, data: dict, nonfinite: int) -> None:
    """InputError naming the sample if some output overflowed to +-inf: finite inputs at the
    edge of what the model represents (X next to the end of its range, an absurd force or
    velocity). ``nonfinite``: the kernels' count of NaN and inf outputs (0: nothing to do);
    NaN is handled by ``_check_output``."""
    if nonfinite == 0:
        return
    bad = np.zeros(data["X"].size, dtype=bool)
    for values in fields.values():
        bad |= np.isinf(values)
    if bad.any():
        i = int(np.argmax(bad))
        name = next(n for n, v in fields.items() if np.isinf(v[i]))
        given = ", ".join(f"{k}[{i}]={v[i]:g}" for k, v in data.items())
        raise InputError(f"{given} gives {name} = {fields[name][i]:g}: the input is beyond "
                         "what the model represents in floating point (X at the end of its "
                         "range, or an extreme force, velocity or parameter)")
