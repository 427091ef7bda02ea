"""``ManyResults``: one trajectory evaluated for a table of parameter sets (``Model.evaluate_many``).

Each field is a (sets, samples) array, row s the set s (NaN, or False for the flags, where the
set is invalid); ``valid`` and ``errors`` say which sets the model refused and why.
"""
from __future__ import annotations

from types import MappingProxyType

import numpy as np

from kneestab.core.result import verdict_codes


class ManyResults:
    """Fields as attributes, (sets, samples) arrays: ``res.Ee``, ``res.a2``, ``res.stable``
    (bool), ``res.case`` (int); an invalid set's row is NaN, False or case 0; ``res.verdict_code`` (int8: 2 stable, 1 marginal, 0 unstable,
    the single-set ``Result.verdict_code``). ``valid`` (sets,) bool; ``exceptions``: per set
    None or the ``ParameterError``, ``RangeError``, ``KernelError`` or ``InputError`` that
    ``with_params`` and ``evaluate`` raise for it (``errors``: as text); ``params``: name -> (sets,) values of every parameter;
    ``X``, ``V``, ``FG`` the trajectory (1-D) or trajectories (sets, samples)."""

    def __init__(self, model, params: dict, raw: dict, valid: np.ndarray, exceptions: list,
                 inputs: dict):
        self.model = model
        self.params = MappingProxyType(params)
        self.valid, self.exceptions = valid, exceptions
        self.X, self.V, self.FG = inputs["X"], inputs["V"], inputs["FG"]
        self._raw = raw
        self._fields: dict = {}

    @property
    def errors(self) -> list[str | None]:
        """Per set None or "ParameterError: <message>" (the exception's type and text)."""
        return [None if e is None else f"{type(e).__name__}: {e}" for e in self.exceptions]

    @property
    def names(self) -> list[str]:
        return list(self._raw)

    def __len__(self):
        return self.valid.size

    def __getattr__(self, name):
        raw = self.__dict__.get("_raw", {})
        if name not in raw:
            raise AttributeError(f"ManyResults has no field {name!r}; fields: "
                                 f"{', '.join(raw)} (evaluate_many's outputs= chooses them)")
        fields = self.__dict__["_fields"]
        if name not in fields:
            kind = self.model.metadata["sample"]["fields"][name]["kind"]
            values = raw[name]
            if kind in ("integer", "boolean"):   # an invalid set's NaN row: case 0, False
                values = np.nan_to_num(values, nan=0.0)
                values = values.astype(np.int64) if kind == "integer" else values != 0
            fields[name] = values
        return fields[name]

    @property
    def max_real_eig(self) -> np.ndarray:
        """Re of the critical eigenvalue, (sets, samples)."""
        return self.eig1_re

    @property
    def verdict_code(self) -> np.ndarray:
        if "verdict_code" not in self._fields:
            m = self.params["m"][:, None]
            self._fields["verdict_code"] = verdict_codes(self.a1, self.a2, self.Ee, self.S,
                                                         self.Ef, self.B, m)
        return self._fields["verdict_code"]

    def result(self, s: int):
        """Set s as the ``Result`` that ``with_params(...).evaluate(X, V, FG)`` returns."""
        if not self.valid[s]:
            raise IndexError(f"set {s} is invalid: {self.errors[s]}")
        one = self.X.ndim == 1
        trajectory = (a if one else a[s] for a in (self.X, self.V, self.FG))
        return self.model.with_params(**{n: float(v[s]) for n, v in self.params.items()}
                                      ).evaluate(*trajectory)

    def __repr__(self):
        return (f"<ManyResults {len(self)} sets x {self.X.shape[-1]} samples of {self.model!r}: "
                f"{int(self.valid.sum())} valid>")
