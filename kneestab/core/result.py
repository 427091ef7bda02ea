"""``Result``: the stability analysis of a trajectory, one NumPy array per quantity."""
from __future__ import annotations

import numpy as np

from kneestab._files import jsonable
from kneestab._protocol import Reported
from kneestab.errors import InputError

#: units of the kernel inputs (and of ``t``); every output's unit is in the generated metadata
INPUT_UNITS = {"t": "s", "X": "m", "V": "m/s", "FG": "N"}
#: |a2| at most this fraction of its terms (|Ee S| + |Ef B|)/m is "marginal": on the stability
#: boundary within rounding. The paper's case-1 minimum (stiffness_margin = 0) has a2 = 0
#: exactly, which the kernels compute from Ee S - Ef B with Ee and Ef themselves solved from
#: Eq. 1: a difference of terms some 1e4 N/m each, rounded to ~1e-16 of them per operation
#: (measured |a2| / terms <= 8e-17 at k = 0 on the four variants' default bends)
MARGINAL_TOLERANCE = 1e-9
#: the three verdicts, in the order of their codes 0, 1, 2 (``Result.verdict_code``)
VERDICTS = ("unstable", "marginal", "stable")


class Result(Reported):
    """Fields are attributes: ``res.Ge``, ``res.S``, ``res.eig`` (N, 2) complex, ...

    ``eig[:, 0]`` is the eigenvalue with the larger real part (the critical one).
    ``case`` is int, ``solvable``/``feasible``/``stable`` are bool. ``t``, ``X``, ``V``,
    ``FG`` are the inputs (``t`` None if not given). ``units`` gives the unit of every column
    of ``as_dict``; ``to_dataframe()`` the columns as a pandas DataFrame.
    """

    def __init__(self, fields: dict, inputs: dict, prescribed: bool, model):
        self.model = model
        self.prescribed = prescribed
        self.t = inputs.get("t")
        self.X, self.V, self.FG = inputs["X"], inputs["V"], inputs["FG"]
        self._raw = fields            # float rows of the kernel output, converted on first use
        self._fields: dict = {}

    @property
    def fields(self) -> dict:
        """field -> {unit, meaning, kind} of every output (the generated metadata)."""
        return self.model.metadata["sample"]["fields"]

    def _field(self, name):
        if name not in self._fields:
            values = self._raw[name]
            kind = self.fields[name]["kind"]
            if kind == "integer":
                values = values.astype(np.int64)
            elif kind == "boolean":
                values = values != 0
            self._fields[name] = values
        return self._fields[name]

    def __getattr__(self, name):
        # only __dict__ here: on a half-built copy (unpickling) there is no _raw yet, and
        # anything that reached __getattr__ again would recurse
        raw = self.__dict__.get("_raw", {})
        if name in raw and not name.startswith("eig"):
            return self._field(name)
        fields = ", ".join(n for n in raw if not n.startswith("eig"))
        raise AttributeError(f"Result has no field {name!r}; fields: {fields}")

    @property
    def eig(self) -> np.ndarray:
        """(N, 2) complex eigenvalues; column 0 has the larger real part."""
        if "eig" not in self._fields:
            eig = np.empty((self.X.size, 2), dtype=np.complex128)
            eig.real[:, 0], eig.imag[:, 0] = self._raw["eig1_re"], self._raw["eig1_im"]
            eig.real[:, 1], eig.imag[:, 1] = self._raw["eig2_re"], self._raw["eig2_im"]
            self._fields["eig"] = eig
        return self._fields["eig"]

    def __len__(self):
        return self.X.size

    @property
    def verdict_code(self) -> np.ndarray:
        """Per sample 2 stable, 1 marginal, 0 unstable (``VERDICTS``; Eq. 13 with a tolerance).

        Stable: a1 < 0 and a2 < -tol; marginal: a1 <= 0 and |a2| <= tol; unstable otherwise,
        with tol = MARGINAL_TOLERANCE (|Ee S| + |Ef B|)/m, the rounding of Eq. 14's terms.
        ``stable`` is the kernels' strict a1 < 0 and a2 < 0, which flips by rounding alone on
        the boundary a2 = 0 (the paper's case-1 minimum); the verdict does not.
        """
        if "verdict_code" not in self._fields:
            self._fields["verdict_code"] = verdict_codes(self.a1, self.a2, self.Ee, self.S,
                                                         self.Ef, self.B, self.model.params["m"])
        return self._fields["verdict_code"]

    @property
    def verdict(self) -> np.ndarray:
        """Per sample "stable", "marginal" or "unstable" (``verdict_code``)."""
        return np.asarray(VERDICTS)[self.verdict_code]

    @property
    def marginal(self) -> np.ndarray:
        """Samples on the stability boundary within rounding (``verdict_code`` 1)."""
        return self.verdict_code == 1

    @property
    def names(self) -> list[str]:
        return [n for n in self._raw if not n.startswith("eig")]

    @property
    def max_real_eig(self) -> np.ndarray:
        """Re of the critical eigenvalue per sample (``eig[:, 0].real``, without building
        the complex array)."""
        return self._raw["eig1_re"]

    @property
    def columns(self) -> list[str]:
        """The column names of ``as_dict``: the inputs (``t`` if given), every field, then the
        eigenvalues' parts ``eig1_re, eig1_im, eig2_re, eig2_im``."""
        inputs = [n for n in INPUT_UNITS if n != "t" or self.t is not None]
        return inputs + self.names + [n for n in self._raw if n.startswith("eig")]

    @property
    def units(self) -> dict[str, str]:
        """Column name (``columns``) -> unit: ``"1"`` dimensionless, ``""`` the case number and
        the flags; the outputs' units are the generated metadata's."""
        return {n: INPUT_UNITS[n] if n in INPUT_UNITS else self.fields[n]["unit"]
                for n in self.columns}

    def _column(self, name):
        if name in INPUT_UNITS:
            return getattr(self, name)
        # the eigenvalues' parts are the kernel's own float rows
        return self._raw[name] if name.startswith("eig") else self._field(name)

    def as_dict(self) -> dict[str, np.ndarray]:
        """Column name -> array, eigenvalues split into real and imaginary parts."""
        return {name: self._column(name) for name in self.columns}

    def to_dataframe(self):
        """The columns of ``as_dict`` as a ``pandas.DataFrame``, one row per sample, with the
        units in ``df.attrs["units"]``. pandas is optional: ``pip install kneestab[pandas]``."""
        try:
            import pandas as pd
        except ImportError:
            raise InputError("Result.to_dataframe needs pandas: "
                             "pip install kneestab[pandas]") from None
        df = pd.DataFrame(self.as_dict())
        df.attrs["units"] = self.units
        return df

    def plot(self, **kwargs):
        """The trajectory, geometric functions, activations and Re(lambda) over the cycle
        (``kneestab.report.trajectory_figure``; keyword arguments are passed on).

        A notebook convenience: kneestab.report is imported only when it is called (the one
        exception of the layering test), so importing this module loads no matplotlib.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from kneestab.report.figures import trajectory_figure
        return trajectory_figure(self, **kwargs)

    def summary(self) -> dict:
        """Fractions of the samples stable / feasible / both, activation ranges, max Re lambda."""
        ok = self.stable & self.feasible
        re = self.max_real_eig
        finite = np.isfinite(re)
        return {
            "samples": len(self),
            "fraction_stable": float(self.stable.mean()),
            "fraction_marginal": float(self.marginal.mean()),
            "fraction_feasible": float(self.feasible.mean()),
            "fraction_stable_and_feasible": float(ok.mean()),
            "fraction_case": {c: float((self.case == c).mean()) for c in (1, 2, 3, 4)},
            "Ee_range": finite_range(self.Ee),
            "Ef_range": finite_range(self.Ef),
            "max_real_eigenvalue": float(re[finite].max()) if finite.any() else float("nan"),
            "unsolvable_samples": int((~self.solvable).sum()),
        }

    def to_dict(self) -> dict:
        """The summary and every column (``as_dict``) as lists, JSON-ready."""
        return {"summary": jsonable(self.summary()), "columns": jsonable(self.as_dict())}

    def __repr__(self):
        s = self.summary()
        return (f"<Result {s['samples']} samples of {self.model!r}: "
                f"stable {s['fraction_stable']:.0%}, feasible {s['fraction_feasible']:.0%}>")


def verdict_codes(a1, a2, Ee, S, Ef, B, m) -> np.ndarray:
    """2 stable, 1 marginal, 0 unstable (``Result.verdict_code``), elementwise (int8)."""
    with np.errstate(invalid="ignore"):  # NaN where unsolvable: unstable
        tol = MARGINAL_TOLERANCE * (np.abs(Ee * S) + np.abs(Ef * B)) / m
        code = np.where((a1 < 0) & (a2 < -tol), 2,
                        np.where((a1 <= 0) & (np.abs(a2) <= tol), 1, 0))
    return code.astype(np.int8)


def finite_range(a) -> tuple[float, float]:
    """(min, max) of the finite entries; NaNs if there are none."""
    a = np.asarray(a)[np.isfinite(a)]
    return (float(a.min()), float(a.max())) if a.size else (float("nan"), float("nan"))


def runs(mask) -> list[tuple[int, int]]:
    """(first, last) indices of each run of consecutive True entries."""
    edges = np.flatnonzero(np.diff(np.r_[0, np.asarray(mask, dtype=int), 0]))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]
