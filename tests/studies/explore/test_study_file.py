"""A bad study file is refused before any work, with a message that names the fix; from the
command line: exit status 2, one line ``kneestab: error: ...``, no --out folder
(issue 14, §5)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import qmc

from kneestab import cli
from kneestab.core import Model
from kneestab.core import parameter_space as space
from kneestab.errors import ParameterError
from kneestab.studies.explore import StudyError, read_study
from tests.studies.explore.support import write_study

#: case -> (study file text, what the message must say)
BAD = {
    "unknown top key": ("sample = 32\n", "unknown study key 'sample' (did you mean 'samples'?)"),
    "unknown parameter": ("[parameters]\nfiso_ee = [15000, 25000]\n",
                          "'fiso_ee' (did you mean 'fiso_e'?)"),
    "unknown trajectory quantity": ("[trajectory]\nfrequncy = [1.2, 1.5]\n",
                                    "'frequncy' (did you mean 'frequency'?)"),
    "unknown variant": ('variants = ["mcr_tri"]\n',
                        "unknown variant 'mcr_tri' (did you mean 'mcr_bi'?)"),
    "unknown method": ('method = "sobl"\n', "unknown method 'sobl' (did you mean 'sobol'?)"),
    "empty range": ("[parameters]\nfiso_e = [25000, 15000]\n",
                    "fiso_e = [25000, 15000] is empty: low > high"),
    "fixed but not a number": ('[parameters]\nlo = "0.45"\n', "lo = '0.45'"),
    "degrees on a non-angle": ("[parameters]\nfiso_e = {degrees = [1, 2]}\n",
                               "fiso_e is not an angle"),
    "rho at 1/4": ("[parameters]\nrho_e = [0.1, 0.25]\n", "must stay below 1/4"),
    "rho relative beyond 1/4": ("[parameters]\nrho_f = {relative = [1.0, 3.0]}\n",
                                "must stay below 1/4"),
    "geometry impossible everywhere": (
        'variants = ["hinge_mono", "mcr_bi"]\n[parameters]\n'
        "patellar_tendon_length = [0.001, 0.002]\n",
        "make the mcr_bi geometry impossible at all 256 points"),
    "sobol_indices not a power of 2": ('method = "sobol_indices"\nsets = 100\n',
                                       "sets = 100: Saltelli's scheme"),
    "optimise variant not studied": ('variants = ["hinge_mono"]\n[optimise]\n'
                                     'variant = "mcr_bi"\n',
                                     "unknown [optimise] variant (one of the study's "
                                     "variants) 'mcr_bi'"),
    "invalid TOML": ('name = "unclosed\n', "is not valid TOML"),
    "not UTF-8": (b'name = "caf\xe9"\n', "is not UTF-8 text"),
    "missing file": (None, "cannot read study file"),
}


def _path(tmp_path, text):
    if text is None:
        return tmp_path / "no such study.toml"
    path = tmp_path / "study.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
        return path
    return write_study(tmp_path, text)


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_study_file_is_refused_before_any_work(case, tmp_path, capsys):
    text, message = BAD[case]
    path = _path(tmp_path, text)
    with pytest.raises(StudyError) as exc:
        read_study(path)
    assert type(exc.value) is StudyError and message in str(exc.value)
    assert str(path) in str(exc.value)
    out = tmp_path / "out"
    assert cli.main(["explore", str(path), "--out", str(out), "--no-dashboard"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("kneestab: error: ") and message in captured.err
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    assert not out.exists()


def test_the_impossible_tendon_is_impossible_everywhere():
    """The case above is a real one: with a 1-2 mm patellar tendon ``with_params`` refuses
    the four-bar knee at every point of the box tried, both flexors."""
    names = [n for n, c in space.BOX.items() if c.kind != "trajectory"]
    box = space.BOX["patellar_tendon_length"]
    for row in [*qmc.Sobol(len(names), seed=7).random(32), np.full(len(names), 0.5)]:
        point = {n: space.BOX[n].low + u * (space.BOX[n].high - space.BOX[n].low)
                 for n, u in zip(names, row)}
        for tendon in (0.001, 0.0015, 0.002):
            for flexor in ("mono", "bi"):
                with pytest.raises(ParameterError):
                    Model("mcr", flexor).with_params(**space.parameters_for(
                        {**point, "patellar_tendon_length": tendon}, "mcr", flexor))
    for tendon in (box.low, box.high):   # the box's own tendons are fine
        Model("mcr", "bi").with_params(patellar_tendon_length=tendon)
