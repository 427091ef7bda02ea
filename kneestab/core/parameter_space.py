"""The plausible parameter space of the knee-bend question: tier A, the box (sourced bounds).

Each quantity a global study varies is a *coordinate*: a model parameter itself (``m``,
``fiso_e``), a ratio that keeps a muscle curve or a hinge valid wherever it is sampled
(``rho_e`` = pmax/(fiso vmax) < 1/4, ``lmin_ratio_e`` = lmin/lopt, ``ko_ratio`` = ko/lo), an
attachment point about its default, or a property of the knee bend (its top flexion,
peak-to-peak excursion and frequency). The box bounds each with its source (the parameter-space
table of the project's documentation); ``parameters_for`` turns a point of it into one
variant's ``with_params`` changes and ``knee_bend_of`` into the trajectory, and
``outside_box`` says which coordinates of a model (and the derived ligament lengths) leave it.

This is the one home of the box: ``Model``'s refusals quote it, ``kneestab explore`` samples
it, the plausibility verdict's tier A is "inside it". Tiers B and C (the knee's kinematics) are
in ``core.plausibility``.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from kneestab._validate import known_name
from kneestab.core.trajectories import knee_bend

MM, DEG = 1e-3, math.pi / 180


@dataclass(frozen=True)
class Coordinate:
    """One quantity of the box: ``low``-``high`` (SI, angles in rad) about ``default``.

    ``applies``: the knees or flexors it belongs to (empty: every variant). ``kind``:
    "parameter" (a model parameter), "ratio" (of the parameter ``of``), "trajectory".
    """
    name: str
    low: float
    high: float
    default: float
    unit: str
    source: str
    description: str
    kind: str = "parameter"
    applies: tuple[str, ...] = ()
    of: str = ""

    @property
    def angle(self) -> bool:
        return self.unit == "rad"

    def applies_to(self, knee: str, flexor: str) -> bool:
        """Whether variant ``knee``/``flexor`` has this coordinate."""
        return not self.applies or knee in self.applies or flexor in self.applies


def _c(name, low, high, default, unit, source, description, **kw) -> Coordinate:
    return Coordinate(name, low, high, default, unit, source, description, **kw)


_GAIT = "gait2392"
#: the default bend's top, X = 0.76 + 0.09 m with lo = lu = 0.43 m: 17.49 deg of flexion
_DEFAULT_TOP = math.acos((0.85**2 - 2 * 0.43**2) / (2 * 0.43**2))
_RHO = "KneeExt 0.066; KneeExt-Elastic 0.127 (must be < 0.25)"
_FL = {"dlopt_ratio": (0.0, 0.20, 0.12, "sarcomere plateau 2.0-2.25 um",
                       "plateau width dlopt/lopt"),
       "lmin_ratio": (0.40, 0.70, 0.44, "0.44 van Soest & Bobbert (width 0.56) ... 0.60 "
                      "(sarcomere 1.27/2.125 um); 0.7 steep", "ascending limb's end lmin/lopt"),
       "lmax_ratio": (1.40, 1.80, 1.56, "1.56 van Soest & Bobbert ... 1.72 (sarcomere)",
                      "descending limb's end lmax/lopt")}


def _muscle(s: str, fiso, vmax, pmax, lopt, flexion, sources, applies=()) -> list[Coordinate]:
    """The coordinates of muscle ``s`` ("e" or "f"): absolute fiso, vmax, lopt and optimum
    flexion, the power ratio rho and the force-length ratios (defaults: fiso, vmax and pmax,
    lopt, flexion at the optimum)."""
    out = [_c(f"fiso_{s}", *fiso, "N", sources[0], "isometric force"),
           _c(f"vmax_{s}", *vmax, "m/s", sources[0], "maximal shortening velocity"),
           _c(f"rho_{s}", 0.06, 0.20, pmax / (fiso[2] * vmax[2]), "1", _RHO,
              "power ratio pmax/(fiso vmax)", kind="ratio", of=f"pmax_{s}")]
    out += [_c(f"lopt_{s}", *lopt, "m", sources[1], "optimal fibre length", applies=applies),
            _c(f"flexion_opt_{s}", *(v * DEG for v in flexion), "rad", sources[2],
               "knee flexion at the optimal length", applies=applies)]
    out += [_c(f"{n}_{s}", lo, hi, d, "1", src, desc, kind="ratio",
               of=n.replace("_ratio", "") + f"_{s}", applies=applies)
            for n, (lo, hi, d, src, desc) in _FL.items()]
    return out


def _offset(name: str, default: float, half: float, source: str, description: str):
    return _c(name, default - half, default + half, default, "m", source, description,
              applies=("mcr",))


_LIG = "+-6 mm about the default, inside the ligament-length bands"

#: tier A: every coordinate with its range, default and source (SI, angles in rad)
BOX: dict[str, Coordinate] = {c.name: c for c in [
    _c("m", 55.0, 95.0, 75.0, "kg", "GT23 subjects 62-88 kg; gait2392 75 kg", "body mass"),
    _c("lo", 0.38, 0.50, 0.43, "m", "gait2392 0.40; KneeExt 0.52", "thigh length"),
    _c("lu", 0.38, 0.48, 0.43, "m", "gait2392 0.43; KneeExt 0.45", "shank length"),
    _c("top_flexion", 8 * DEG, 25 * DEG, _DEFAULT_TOP, "rad", "[A]",
       "knee flexion at the top of the bend", kind="trajectory"),
    _c("peak_to_peak", 0.15, 0.22, 0.18, "m", "[P] about 0.2 m",
       "peak-to-peak excursion of X", kind="trajectory"),
    _c("frequency", 1.2, 1.8, 1.5, "Hz", "[P] about 1.5 Hz", "knee bends per second",
       kind="trajectory"),
    *_muscle("e", (12e3, 30e3, 18e3), (0.5, 1.2, 0.8), 1825.0, (0.07, 0.12, 0.09), (40, 100, 60),
             ("KneeExt-Elastic 18 kN / 0.8 m/s; KneeExt 36.9 kN / 0.74; 2 x quadriceps "
              "11-13 kN plus hip extensors (Narici 1992; gait2392)",
              "gait2392 vasti 0.084-0.089, rectus femoris 0.114",
              "Hoy 1990 / KneeExt-Elastic 60 deg; knee-extensor torque peaks at 60-80 deg")),
    *_muscle("f", (3e3, 10e3, 6e3), (0.6, 1.5, 1.0), 760.0, (0.07, 0.20, 0.10), (20, 90, 40),
             ("2 x gait2392 hamstrings 5.2-6.8 kN; about 10 lopt/s",
              "gait2392 hamstrings lopt 0.08-0.20", "[A]"), applies=("mono",)),
    # hinge knee (Sust et al. 1997)
    _c("r", 0.045, 0.065, 0.37 / (2 * math.pi), "m", "knee circumference / 2 pi", "patella radius",
       applies=("hinge",)),
    _c("ku", 0.050, 0.100, 0.080, "m", "KneeExt(-Elastic)", "tendon insertion on the shank",
       applies=("hinge",)),
    _c("ko_ratio", 0.85, 1.0, 1.0, "1", "KneeExt(-Elastic)", "extensor origin ko/lo",
       kind="ratio", of="ko", applies=("hinge",)),
    _c("kof_ratio", 0.70, 1.0, 1.0, "1", "[A]", "flexor origin kof/lo", kind="ratio",
       of="kof", applies=("hinge",)),
    _c("kuf", 0.020, 0.060, 0.040, "m", "hamstring moment arms 2-5 cm",
       "flexor insertion on the shank", applies=("hinge",)),
    # four-bar knee: attachments about their defaults, trochlea, tuberosity, tendon, origins
    *[_offset(f"{lig}_{bone}_{ax}", d, 4 * MM if (lig, bone, ax) == ("acl", "tibia", "y")
              else 6 * MM, _LIG, f"{lig.upper()} {bone} attachment {ax}")
      for (lig, bone, ax), d in {("acl", "femur", "x"): -0.012, ("acl", "femur", "y"): 0.028,
                                 ("acl", "tibia", "x"): 0.010, ("acl", "tibia", "y"): 0.000,
                                 ("pcl", "femur", "x"): 0.008, ("pcl", "femur", "y"): 0.020,
                                 ("pcl", "tibia", "x"): -0.020,
                                 ("pcl", "tibia", "y"): -0.006}.items()],
    _c("trochlea_x", -8 * MM, 8 * MM, 0.0, "m", "inside a 61-64 mm distal femur",
       "trochlea centre x", applies=("mcr",)),
    _c("trochlea_y", 15 * MM, 35 * MM, 25 * MM, "m", "inside a 61-64 mm distal femur",
       "trochlea centre y", applies=("mcr",)),
    _c("trochlea_radius", 35 * MM, 55 * MM, 45 * MM, "m", "inside a 61-64 mm distal femur",
       "trochlea radius", applies=("mcr",)),
    _c("tuberosity_x", 22 * MM, 42 * MM, 32 * MM, "m", "[A]", "tibial tuberosity x",
       applies=("mcr",)),
    _c("tuberosity_y", -45 * MM, -15 * MM, -28 * MM, "m", "[A]", "tibial tuberosity y",
       applies=("mcr",)),
    _c("patellar_tendon_length", 58 * MM, 82 * MM, 70 * MM, "m",
       "half patella about 22 mm + tendon 44 +- 5 mm (PMC7205968)",
       "mid-patella to tuberosity", applies=("mcr",)),
    _c("quadriceps_origin_x", 0.0, 40 * MM, 20 * MM, "m", "[A]", "quadriceps origin x",
       applies=("mcr",)),
    _c("flexor_origin_x", -50 * MM, -10 * MM, -30 * MM, "m", "[A]", "flexor origin x",
       applies=("mcr",)),
    _c("flexor_insertion_x", -50 * MM, -20 * MM, -35 * MM, "m", "[A]",
       "flexor insertion x", applies=("mcr",)),
    _c("flexor_insertion_y", -45 * MM, -5 * MM, -20 * MM, "m", "[A]", "flexor insertion y",
       applies=("mcr",)),
]}

#: bands of quantities derived from the coordinates (tier A as well): name -> (low, high,
#: unit, source). The ligament lengths and the tibial/femoral link ratio of the four-bar.
DERIVED_BANDS = {"acl_length": (26 * MM, 38 * MM, "m", "Cone 2019"),
                 "pcl_length": (33 * MM, 42 * MM, "m", "PCL 37.7 +- 1.9 mm (+- 2.5 SD)"),
                 "link_ratio": (1.2, 1.8, "1", "MRI tibial/femoral link ratio 1.45")}

#: parameters that follow another: the hip-level origins of the four-bar knee's muscles
#: stand at the hip (femur frame y = lo), as the defaults do
FOLLOW_LO = ("quadriceps_origin_y", "flexor_origin_y")

#: the bend's downward acceleration amplitude * (2 pi f)^2 may not exceed g: beyond it the
#: feet leave the ground and it is no knee bend
GRAVITY = 9.81


def coordinates_for(knee: str, flexor: str) -> list[Coordinate]:
    """The box's coordinates variant ``knee``/``flexor`` has (trajectory ones included)."""
    return [c for c in BOX.values() if c.applies_to(knee, flexor)]


@functools.cache
def _plan(knee: str, flexor: str) -> tuple[frozenset[str], frozenset[str]]:
    """The names of the box's plain parameters and of its ratios that the variant has."""
    mine = [c for c in BOX.values() if c.applies_to(knee, flexor)]
    return (frozenset(c.name for c in mine if c.kind == "parameter"),
            frozenset(c.name for c in mine if c.kind == "ratio"))


def parameters_for(point: dict[str, float], knee: str, flexor: str) -> dict[str, float]:
    """``Model.with_params`` changes of variant ``knee``/``flexor`` for a point of the box
    (coordinate name -> value, SI); coordinates the variant lacks and the trajectory's are
    skipped, ratios multiplied out in the order fiso, vmax, lopt first."""
    direct, ratios = _plan(knee, flexor)
    out = {name: float(point[name]) for name in point.keys() & direct}
    for name in point.keys() & ratios:
        c, value = BOX[name], point[name]
        s = c.of[-1]
        if name.startswith("rho"):
            fiso = out.get(f"fiso_{s}", BOX[f"fiso_{s}"].default)
            vmax = out.get(f"vmax_{s}", BOX[f"vmax_{s}"].default)
            out[c.of] = float(value) * fiso * vmax
        elif name in ("ko_ratio", "kof_ratio"):
            out[c.of] = float(value) * out.get("lo", BOX["lo"].default)
        else:
            out[c.of] = float(value) * out.get(f"lopt_{s}", BOX[f"lopt_{s}"].default)
    if knee == "mcr" and "lo" in out:
        out.update({n: out["lo"] for n in FOLLOW_LO})
    return out


def knee_bend_of(point: dict[str, float], samples: int):
    """``t, X, V, FG`` of the knee bend at a point of the box (defaults for what it lacks).

    The top of the bend is where a hinge knee of the point's lo, lu has flexion
    ``top_flexion``: X_top = sqrt(lo^2 + lu^2 + 2 lo lu cos(top_flexion)); the bend is
    X = X_top - p2p/2 (1 - cos(2 pi f t)), the same X(t) for every variant of the point.
    """
    get = {n: float(point.get(n, BOX[n].default))
           for n in ("lo", "lu", "m", "top_flexion", "peak_to_peak", "frequency")}
    lo, lu = get["lo"], get["lu"]
    top = math.sqrt(lo * lo + lu * lu + 2 * lo * lu * math.cos(get["top_flexion"]))
    amplitude = get["peak_to_peak"] / 2
    return knee_bend(samples, mean=top - amplitude, amplitude=amplitude,
                     frequency=get["frequency"], m=get["m"])


def leaves_ground(point: dict[str, float]) -> bool:
    """Whether the bend's downward acceleration exceeds g (the feet leave the ground)."""
    amplitude = float(point.get("peak_to_peak", BOX["peak_to_peak"].default)) / 2
    f = float(point.get("frequency", BOX["frequency"].default))
    return amplitude * (2 * math.pi * f) ** 2 > GRAVITY


def ligament_lengths(params) -> dict[str, float]:
    """ACL and PCL length at extension and the tibial/femoral link ratio of a four-bar knee's
    parameters (femur and tibia frames coincide at extension)."""
    def point(lig, bone):
        return np.array([params[f"{lig}_{bone}_x"], params[f"{lig}_{bone}_y"]])
    acl = float(np.hypot(*(point("acl", "femur") - point("acl", "tibia"))))
    pcl = float(np.hypot(*(point("pcl", "femur") - point("pcl", "tibia"))))
    tibial = float(np.hypot(*(point("acl", "tibia") - point("pcl", "tibia"))))
    femoral = float(np.hypot(*(point("acl", "femur") - point("pcl", "femur"))))
    return {"acl_length": acl, "pcl_length": pcl,
            "link_ratio": tibial / femoral if femoral > 0 else math.inf}


def coordinates_of(params, knee: str, flexor: str) -> dict[str, float]:
    """The box coordinates of a variant's parameter values (the inverse of
    ``parameters_for``; trajectory coordinates are not the model's)."""
    out = {}
    for c in coordinates_for(knee, flexor):
        if c.kind == "parameter":
            out[c.name] = float(params[c.name])
        elif c.kind == "ratio":
            s = c.of[-1]
            if c.name.startswith("rho"):
                denominator = params[f"fiso_{s}"] * params[f"vmax_{s}"]
            elif c.name in ("ko_ratio", "kof_ratio"):
                denominator = params["lo"]
            else:
                denominator = params[f"lopt_{s}"]
            out[c.name] = float(params[c.of]) / float(denominator)
    return out


@dataclass(frozen=True)
class Violation:
    """A coordinate (or derived quantity) outside its tier-A range."""
    name: str
    value: float
    low: float
    high: float
    unit: str
    source: str

    def __str__(self):
        def shown(v):
            return f"{v / DEG:.4g} deg" if self.unit == "rad" else f"{v:.4g} {self.unit}"
        return (f"{self.name} = {shown(self.value)} outside {shown(self.low)} - "
                f"{shown(self.high)} ({self.source})")


def outside_box(model, point: dict[str, float] | None = None) -> list[Violation]:
    """The coordinates of ``model`` (and of the trajectory ``point``, if given) outside the
    box, with the four-bar's ligament lengths and link ratio; empty: tier A is met."""
    values = coordinates_of(model.params, model.knee, model.flexor)
    for name, value in (point or {}).items():
        if BOX[name].kind == "trajectory":
            values[name] = float(value)
    tolerance = 1e-9  # a ratio multiplied out and divided back rounds by an ulp or two
    out = []
    for name, value in values.items():
        c = BOX[name]
        width = tolerance * max(abs(c.low), abs(c.high))
        if not c.low - width <= value <= c.high + width:
            out.append(Violation(name, value, c.low, c.high, c.unit, c.source))
    if model.knee == "mcr":
        for name, value in ligament_lengths(model.params).items():
            low, high, unit, source = DERIVED_BANDS[name]
            if not low <= value <= high:
                out.append(Violation(name, value, low, high, unit, source))
    return out


def plausible_range(name: str) -> tuple[float, float] | None:
    """(low, high) of model parameter ``name`` in the box at the other coordinates'
    defaults (pmax from rho at the default fiso and vmax), or None if the box lacks it."""
    if name in BOX and BOX[name].kind == "parameter":
        return BOX[name].low, BOX[name].high
    for c in BOX.values():
        if c.of == name:
            s = c.of[-1]
            if c.name.startswith("rho"):
                scale = BOX[f"fiso_{s}"].default * BOX[f"vmax_{s}"].default
            elif c.name in ("ko_ratio", "kof_ratio"):
                scale = BOX["lo"].default
            else:
                scale = BOX[f"lopt_{s}"].default
            return c.low * scale, c.high * scale
    return None


def check_point(point: dict[str, float]) -> None:
    """``ParameterError`` naming the first unknown coordinate of ``point``."""
    for name in point:
        known_name(name, BOX, "coordinate of the parameter space")
