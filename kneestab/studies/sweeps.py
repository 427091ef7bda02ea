"""Parameter sweeps: how the stability of a knee bend depends on assumed parameters. One
concept, so one module (~520 lines): ``SweepResult`` and the sweeps that fill it, most of it
their numpydoc documentation.

The paper's research question (d) is the influence of the force-length relation's slopes;
many other parameters (flexor attachments, optimum angles) are assumed, not measured. This
module evaluates one model for many parameter sets along one trajectory with the minimal
stabilising activations and records, per set, how much of the cycle is stable and feasible.

Parameters are kernel inputs, so a sweep needs no re-derivation: all sets go through one
``Model.evaluate_many`` (the ``prepare`` kernel over the sets, the vector sample kernel over
every set and sample on every core), 10^4 parameter sets of a 200-sample cycle in well
under a second (``bench/bench.py`` measures it).

Functions
---------
sweep
    Any parameters: a grid (Cartesian product of 1-D value arrays) or an explicit list of sets.
force_length_sweep
    2-D grid of the widths (inverse slopes) of the ascending and descending limbs.
plateau_sweep
    1-D sweep of the force-length plateau width ``dlopt``.
uncertain_parameter_sweeps
    1-D sweeps of the most uncertain assumed parameters around their current values.

Examples
--------
>>> import numpy as np, kneestab
>>> from kneestab import sweeps
>>> t, X, V, FG = kneestab.knee_bend(200)
>>> model = kneestab.Model(knee="mcr", flexor="bi")
>>> res = sweeps.sweep(model, {"flexor_insertion_x": np.linspace(-0.045, -0.025, 5)}, X, V, FG)
>>> res.stable_ranges()       # whole-cycle stable and feasible spans: none with the defaults
[]
>>> fl = sweeps.force_length_sweep(model, X, V, FG, muscle="e")   # 7 x 7 grid of limb widths
>>> fl.shape, fl.names
((7, 7), ('ascending_factor', 'descending_factor'))
>>> fig = kneestab.report.sweep_map_figure(fl)   # its figure
"""
from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from kneestab._files import jsonable
from kneestab._progress import ProgressFn, report
from kneestab._protocol import Reported
from kneestab.core import runs
from kneestab.errors import InputError, ParameterError

__all__ = ["SweepResult", "sweep", "force_length_sweep", "plateau_sweep", "limb_widths",
           "uncertain_parameter_sweeps", "METRICS",
           "UNCERTAIN"]

#: per-set quantities of a ``SweepResult`` (arrays shaped like the grid) -> meaning
METRICS = {
    "fraction_stable": "fraction of the samples with a1 < 0 and a2 < 0 (res.stable)",
    "fraction_feasible": "fraction of the samples with feasible activations (res.feasible)",
    "fraction_stable_and_feasible": "fraction of the samples both stable and feasible",
    "whole_cycle_stable_and_feasible": "every sample stable and feasible (bool)",
    "max_real_eigenvalue": "max over the samples of Re(eig[:, 0]) (1/s), NaN-safe",
}

#: the evaluate_many outputs the per-set metrics need
OUTPUTS = ("stable", "feasible", "eig1_re")

#: default factors on the force-length limb widths and on the plateau width
LIMB_FACTORS = np.linspace(0.5, 2.0, 7)
PLATEAU_FACTORS = np.linspace(0.25, 3.0, 12)
LIMB_FACTORS.flags.writeable = PLATEAU_FACTORS.flags.writeable = False



class SweepResult(Reported):
    """Per-parameter-set stability of one trajectory, as NumPy arrays shaped like the grid.

    Attributes
    ----------
    names : tuple of str
        The swept quantities: parameter names for ``sweep``, or e.g. ``ascending_factor``,
        ``descending_factor`` for ``force_length_sweep``.
    axes : tuple of ndarray or None
        For a grid, the 1-D values of each name (``shape == tuple(len(a) for a in axes)``);
        None for an explicit list of parameter sets.
    shape : tuple of int
        Grid shape, or ``(n_sets,)`` for a list.
    values : dict of str -> ndarray
        Each name's value at every set, shaped like ``shape`` (a grid's axes broadcast; for a
        list, the model's current value where a set does not change the name).
    params : list of dict
        The parameter changes passed to ``Model.with_params`` for each set, flat in C order
        (``np.ravel`` order of the grid arrays).
    units, labels : dict of str -> str
        Unit and axis label of each name.
    fraction_stable, fraction_feasible, fraction_stable_and_feasible : ndarray of float
        Fractions of the samples, NaN where the set is impossible (see ``error``).
    whole_cycle_stable_and_feasible : ndarray of bool
        Every sample of the cycle stable and feasible (False where impossible).
    max_real_eigenvalue : ndarray of float
        Largest Re(lambda) over the cycle (1/s); NaN if impossible or no finite eigenvalue.
    error : ndarray of object
        None, or ``"ParameterError: ..."`` / ``"RangeError: ..."`` for an impossible set.
    model : kneestab.Model
        The model the changes were applied to.
    samples : int
        Samples of the trajectory.
    seconds : float
        Wall time of the sweep.
    info : dict
        Extra description (e.g. the default limb widths of a force-length sweep).
    """

    def __init__(self, names, axes, shape, values, params, units, labels, metrics, error,
                 model, samples, seconds, info=None):
        self.names = tuple(names)
        self.axes = None if axes is None else tuple(np.asarray(a, dtype=float) for a in axes)
        self.shape = tuple(shape)
        self.values = {k: np.asarray(v, dtype=float).reshape(self.shape)
                       for k, v in values.items()}
        self.params = list(params)
        self.units = dict(units)
        self.labels = dict(labels)
        for name in METRICS:
            setattr(self, name, np.asarray(metrics[name]).reshape(self.shape))
        self.error = np.asarray(error, dtype=object).reshape(self.shape)
        self.model = model
        self.samples = int(samples)
        self.seconds = float(seconds)
        self.info = dict(info or {})

    @property
    def is_grid(self) -> bool:
        return self.axes is not None

    @property
    def size(self) -> int:
        """Number of parameter sets."""
        return int(np.prod(self.shape))

    @property
    def ok(self) -> np.ndarray:
        """True where the parameter set was possible (no ``error``)."""
        return np.vectorize(lambda e: e is None, otypes=[bool])(self.error)

    def summary(self) -> dict:
        """Names, shape, impossible sets, the range of the fraction stable and feasible and
        how many sets are stable and feasible over the whole cycle."""
        frac = self.fraction_stable_and_feasible
        finite = frac[np.isfinite(frac)]
        return {"names": list(self.names), "shape": list(self.shape), "sets": self.size,
                "impossible": int((~self.ok).sum()),
                "whole_cycle_stable_and_feasible": int(self.whole_cycle_stable_and_feasible.sum()),
                "fraction_stable_and_feasible_range": ([float(finite.min()), float(finite.max())]
                                                       if finite.size else None),
                "seconds": self.seconds}

    def to_dict(self) -> dict:
        """The summary and one record per parameter set (``as_records``), JSON-ready."""
        return {"summary": jsonable(self.summary()), "records": self.as_records()}

    def as_records(self) -> list[dict]:
        """One JSON-able dict per parameter set (flat C order): the swept names, the
        parameter changes, the metrics and ``error``; NaN becomes None."""
        records = []
        flat = {k: v.ravel() for k, v in self.values.items()}
        metrics = {name: getattr(self, name).ravel() for name in METRICS}
        errors = self.error.ravel()
        for i in range(self.size):
            rec = {k: jsonable(float(v[i])) for k, v in flat.items()}
            for k, v in self.params[i].items():
                rec.setdefault(k, jsonable(float(v)))
            for name, arr in metrics.items():
                rec[name] = bool(arr[i]) if arr.dtype == bool else jsonable(float(arr[i]))
            rec["error"] = errors[i]
            records.append(rec)
        return records

    def swept_name(self, what: str) -> str:
        """The one name along which this result varies (1-D sweep), else InputError."""
        if self.is_grid:
            varying = [n for n, a in zip(self.names, self.axes) if a.size > 1]
            if len(varying) > 1:
                raise InputError(f"{what} needs a 1-D sweep; this grid varies {varying}")
            return varying[0] if varying else self.names[0]
        if len(self.names) != 1:
            raise InputError(f"{what} needs a sweep of one name; this list sets "
                             f"{list(self.names)}")
        return self.names[0]

    def stable_ranges(self, name: str | None = None) -> list[tuple[float, float]]:
        """Contiguous ranges of a 1-D sweep's value over which the whole cycle is stable and
        feasible.

        Parameters
        ----------
        name : str, optional
            The swept name (default: the one that varies).

        Returns
        -------
        list of (float, float)
            ``(first, last)`` swept values of each run of consecutive whole-cycle stable and
            feasible sets, in increasing order of the value; impossible sets break a run.
            The ranges are sampled: the true boundaries lie between a range's end and the
            neighbouring swept value. A single stable value gives ``(v, v)``.
        """
        varying = self.swept_name("stable_ranges")
        if name is None:
            name = varying
        if name != varying:
            raise InputError(f"{name!r} is not the swept name of this result ({varying!r})")
        x = self.values[name].ravel()
        good = self.whole_cycle_stable_and_feasible.ravel()
        order = np.argsort(x, kind="stable")
        x, good = x[order], good[order]
        return [(float(x[a]), float(x[b])) for a, b in runs(good)]

    def plot(self, title: str | None = None):
        """A heat map of a 2-D grid or a line plot of a 1-D sweep
        (``kneestab.report.sweep_map_figure``).

        A notebook convenience: kneestab.report is imported only when it is called (the one
        exception of the layering test), so importing this module loads no matplotlib.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from kneestab.report.sweeps import sweep_map_figure
        return sweep_map_figure(self, title=title)

    def __repr__(self):
        ok = self.ok
        whole = int(self.whole_cycle_stable_and_feasible.sum())
        kind = "grid " + "x".join(map(str, self.shape)) if self.is_grid else f"{self.size} sets"
        return (f"<SweepResult {kind} over {', '.join(self.names)} of {self.model!r}: "
                f"{int((~ok).sum())} impossible, {whole} whole-cycle stable and feasible>")


def _axis(name, values) -> np.ndarray:
    a = np.atleast_1d(np.asarray(values, dtype=float))
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"values of {name!r} must be a non-empty 1-D array, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"values of {name!r} must be finite")
    return a


def _check_names(model, names: Iterable[str]) -> None:
    unknown = [n for n in names if n not in model.parameter_info]
    if unknown:
        raise ParameterError(f"unknown parameter(s) {unknown} for knee={model.knee}, "
                             f"flexor={model.flexor}; known: {', '.join(model.parameter_info)}")


def _evaluate_sets(model, sets: Sequence[Mapping[str, float]], X, V, FG,
                   progress: ProgressFn | None):
    """Every ``model.with_params(**s).evaluate(X, V, FG)`` in one ``Model.evaluate_many``:
    (metrics dict of arrays, errors)."""
    many = model.evaluate_many(list(sets), X, V, FG, outputs=OUTPUTS)
    stable, feasible = many.stable, many.feasible
    both = stable & feasible
    re = many.eig1_re
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN rows: NaN, as wanted
        largest = np.nanmax(re, axis=1)
    out = {"fraction_stable": stable.mean(axis=1),
           "fraction_feasible": feasible.mean(axis=1),
           "fraction_stable_and_feasible": both.mean(axis=1),
           "whole_cycle_stable_and_feasible": both.all(axis=1) & many.valid,
           "max_real_eigenvalue": largest}
    for name in METRICS:
        if out[name].dtype != bool:
            out[name] = np.where(many.valid, out[name], np.nan)
    report(progress, len(sets), len(sets), "parameter sets evaluated")
    return out, many.errors


def _run(model, names, axes, shape, values, sets, X, V, FG, progress, units=None, labels=None,
         info=None) -> SweepResult:
    t0 = time.perf_counter()
    metrics, errors = _evaluate_sets(model, sets, X, V, FG, progress)
    seconds = time.perf_counter() - t0
    units = {n: (units or {}).get(n) or model.parameter_info[n].unit for n in names}
    labels = {n: (labels or {}).get(n, n) for n in names}
    return SweepResult(names, axes, shape, values, sets, units, labels, metrics, errors, model,
                       np.size(X), seconds, info)


def sweep(model, changes: Mapping[str, Sequence[float]] | Sequence[Mapping[str, float]], X, V,
          FG, *, progress: ProgressFn | None = None) -> SweepResult:
    """Evaluate ``model`` for many parameter sets along one trajectory (minimal activations).

    Parameters
    ----------
    model : kneestab.Model
        The base model; each set is ``model.with_params(**set)``.
    changes : dict of str -> array-like, or list of dict
        A dict gives a grid: the Cartesian product of the 1-D value arrays, in the dict's
        order (``result.shape == (len(v0), len(v1), ...)``, C order). A list gives explicit
        parameter sets (``result.shape == (len(list),)``); names a set leaves out keep the
        model's values.
    X, V, FG : array-like
        The trajectory (see ``Model.evaluate``).
    progress : callable(done, total, message), optional
        ``progress(done, total, message)``, called once all sets are evaluated
        (``kneestab._progress.print_progress`` prints a line on stderr).

    Returns
    -------
    SweepResult

    Raises
    ------
    ParameterError
        For an unknown parameter name (before anything is evaluated). A parameter set that is
        impossible (``ParameterError`` from ``with_params``, e.g. a force-length corner
        crossing the plateau, ``RangeError``: X outside the set's geometric range, or a
        ``KernelError`` of that set) is recorded in ``result.error``, not raised.
    InputError
        Malformed trajectory arrays.

    Notes
    -----
    All sets go through one ``Model.evaluate_many``: about 0.1 us per set and sample (hinge,
    two cores), plus a ``with_params`` for each impossible set (its message).
    """
    if isinstance(changes, Mapping):
        names = list(changes)
        if not names:
            raise InputError("sweep needs at least one parameter to vary")
        _check_names(model, names)
        axes = [_axis(n, changes[n]) for n in names]
        shape = tuple(a.size for a in axes)
        sets = [dict(zip(names, map(float, point))) for point in itertools.product(*axes)]
        grids = np.meshgrid(*axes, indexing="ij")
        values = dict(zip(names, grids))
    else:
        sets = [dict(s) for s in changes]
        if not sets:
            raise InputError("sweep needs at least one parameter set")
        names = list(dict.fromkeys(k for s in sets for k in s))
        _check_names(model, names)
        axes, shape = None, (len(sets),)
        current = model.params
        values = {n: np.array([float(s.get(n, current[n])) for s in sets]) for n in names}
    return _run(model, names, axes, shape, values, sets, X, V, FG, progress)


def _muscles(muscle: str) -> tuple[str, ...]:
    if muscle not in ("e", "f", "both"):
        raise InputError(f"muscle must be 'e' (extensor), 'f' (flexor) or 'both', got {muscle!r}")
    return ("e", "f") if muscle == "both" else (muscle,)


def limb_widths(model, muscle: str) -> dict[str, float]:
    """Ascending and descending limb widths of a muscle's trapezoidal force-length relation.

    ``ascending = lopt - dlopt/2 - lmin`` and ``descending = lmax - lopt - dlopt/2`` (m of
    muscle length); the force-length factor rises (falls) linearly over them, so the slopes
    are ``1/ascending`` and ``-1/descending`` (1/m).
    """
    if muscle not in ("e", "f"):
        raise InputError(f"muscle must be 'e' or 'f', got {muscle!r}")
    p = model.params
    lopt, half = p[f"lopt_{muscle}"], p[f"dlopt_{muscle}"] / 2
    return {"ascending": lopt - half - p[f"lmin_{muscle}"],
            "descending": p[f"lmax_{muscle}"] - lopt - half}


def force_length_sweep(model, X, V, FG, factors=LIMB_FACTORS, muscle: str = "e",
                       *, descending_factors=None,
                       progress: ProgressFn | None = None) -> SweepResult:
    """2-D sweep of the widths of the force-length relation's ascending and descending limbs.

    The trapezoidal force-length factor rises from 0 at ``lmin`` to 1 at ``lopt - dlopt/2``
    and falls from 1 at ``lopt + dlopt/2`` to 0 at ``lmax``; its slopes are 1/width of the
    limbs (1/m; the paper's research question d). Keeping ``lopt`` and ``dlopt``, the limb
    widths are scaled by factors of the model's current widths ``w_asc``, ``w_desc``
    (``limb_widths``):

        lmin = lopt - dlopt/2 - f_asc * w_asc,   lmax = lopt + dlopt/2 + f_desc * w_desc,

    so factor 2 halves a slope, factor 0.5 doubles it. A set with ``lmin <= 0`` (with the
    defaults ``w_asc`` is about lopt/2, so factor 2 does this) is recorded as impossible
    (``ParameterError`` in ``result.error``), not raised.

    Parameters
    ----------
    model : kneestab.Model
    X, V, FG : array-like
        The trajectory.
    factors : array-like
        Ascending-limb width factors (and descending ones unless ``descending_factors``).
    muscle : {"e", "f", "both"}
        Extensor, flexor, or both with the same factors.
    descending_factors : array-like, optional
        Descending-limb width factors (default: ``factors``).
    progress : callable(done, total, message), optional

    Returns
    -------
    SweepResult
        Grid over ``("ascending_factor", "descending_factor")``; ``result.params`` holds the
        ``lmin_*``/``lmax_*`` of each set, ``result.info`` the default widths and slopes.
    """
    muscles = _muscles(muscle)
    asc = _axis("factors", factors)
    desc = asc if descending_factors is None else _axis("descending_factors", descending_factors)
    p = model.params
    widths = {m: limb_widths(model, m) for m in muscles}
    sets = []
    for fa, fd in itertools.product(asc, desc):
        s = {}
        for m in muscles:
            lopt, half = p[f"lopt_{m}"], p[f"dlopt_{m}"] / 2
            s[f"lmin_{m}"] = lopt - half - fa * widths[m]["ascending"]
            s[f"lmax_{m}"] = lopt + half + fd * widths[m]["descending"]
        sets.append(s)
    names = ("ascending_factor", "descending_factor")
    grids = np.meshgrid(asc, desc, indexing="ij")
    what = {"e": "extensor", "f": "flexor"}
    who = " and ".join(what[m] for m in muscles)
    labels = {"ascending_factor": f"{who} ascending-limb width / default",
              "descending_factor": f"{who} descending-limb width / default"}
    info = {"muscle": muscle, "kind": "force_length"}
    for m in muscles:
        info[f"ascending_width_{m}"] = widths[m]["ascending"]
        info[f"descending_width_{m}"] = widths[m]["descending"]
        info[f"ascending_slope_{m}"] = 1.0 / widths[m]["ascending"]
        info[f"descending_slope_{m}"] = -1.0 / widths[m]["descending"]
    return _run(model, names, (asc, desc), (asc.size, desc.size), dict(zip(names, grids)), sets,
                X, V, FG, progress, units={n: "1" for n in names}, labels=labels, info=info)


def plateau_sweep(model, X, V, FG, factors=PLATEAU_FACTORS, muscle: str = "e", *,
                  keep: str = "slopes", progress: ProgressFn | None = None) -> SweepResult:
    """1-D sweep of the force-length plateau width: ``dlopt = factor * dlopt(model)``.

    Parameters
    ----------
    model : kneestab.Model
    X, V, FG : array-like
        The trajectory.
    factors : array-like
        Plateau width factors (> 0; ``dlopt <= 0`` is recorded as impossible).
    muscle : {"e", "f", "both"}
    keep : {"slopes", "corners"}
        ``"slopes"`` (default): ``lmin`` and ``lmax`` move with the plateau's ends so the limb
        widths, hence the slopes (1/width), stay; only the plateau changes. ``"corners"``:
        ``lmin`` and ``lmax`` stay, so a wider plateau also steepens both limbs.
    progress : callable(done, total, message), optional

    Returns
    -------
    SweepResult
        Over ``"plateau_factor"``; ``result.params`` holds the changed parameters.
    """
    muscles = _muscles(muscle)
    if keep not in ("slopes", "corners"):
        raise InputError(f"keep must be 'slopes' or 'corners', got {keep!r}")
    fac = _axis("factors", factors)
    p = model.params
    widths = {m: limb_widths(model, m) for m in muscles}
    sets = []
    for f in fac:
        s = {}
        for m in muscles:
            dl = f * p[f"dlopt_{m}"]
            s[f"dlopt_{m}"] = dl
            if keep == "slopes":
                s[f"lmin_{m}"] = p[f"lopt_{m}"] - dl / 2 - widths[m]["ascending"]
                s[f"lmax_{m}"] = p[f"lopt_{m}"] + dl / 2 + widths[m]["descending"]
        sets.append(s)
    what = {"e": "extensor", "f": "flexor"}
    label = " and ".join(what[m] for m in muscles) + " plateau width / default"
    info = {"muscle": muscle, "keep": keep, "kind": "plateau",
            **{f"dlopt_{m}": p[f"dlopt_{m}"] for m in muscles}}
    return _run(model, ("plateau_factor",), (fac,), (fac.size,), {"plateau_factor": fac}, sets,
                X, V, FG, progress, units={"plateau_factor": "1"},
                labels={"plateau_factor": label}, info=info)


#: the most uncertain assumed [A] parameters per knee (flexor attachments), then for all
UNCERTAIN = {
    "hinge": ("kuf", "kof"),
    "mcr": ("flexor_insertion_x", "flexor_insertion_y", "flexor_origin_x"),
    "all": ("flexion_opt_e", "flexion_opt_f", "hip_knee_ratio"),
}


def uncertain_parameter_sweeps(model, X, V, FG, n: int = 9, *, relative: float = 0.30,
                               degrees: float = 15.0,
                               progress: ProgressFn | None = None) -> dict[str, SweepResult]:
    """1-D sweeps of the most uncertain assumed parameters around the model's values.

    Swept: the flexor attachments (hinge: ``kuf``, ``kof``; MCR: ``flexor_insertion_x``,
    ``flexor_insertion_y``, ``flexor_origin_x``), the optimum angles ``flexion_opt_e``,
    ``flexion_opt_f``, and ``hip_knee_ratio`` if the model has it (``flexor="bi_geometric"``).
    Lengths and ratios span ``value * (1 +- relative)`` (default +-30 %), angles (unit rad)
    ``value +- degrees`` (default +-15 deg), ``n`` values each (odd ``n`` includes the model's
    value). Each sweep changes one parameter; the others keep the model's values.

    Returns
    -------
    dict of str -> SweepResult
        Parameter name -> its 1-D sweep (use ``stable_ranges()``).
    """
    if n < 1:
        raise InputError(f"n must be >= 1, got {n}")
    names = [p for p in UNCERTAIN[model.knee] + UNCERTAIN["all"] if p in model.parameter_info]
    u = np.linspace(-1.0, 1.0, n) if n > 1 else np.zeros(1)
    out = {}
    for name in names:
        value = model.params[name]
        if model.parameter_info[name].unit == "rad":
            grid = value + math.radians(degrees) * u
        else:
            span = relative * (abs(value) or abs(model.parameter_info[name].default) or 0.01)
            grid = value + span * u
        out[name] = sweep(model, {name: grid}, X, V, FG, progress=progress)
    return out
