"""The paper's question across the plausible parameter space (``kneestab explore``).

A study file names the variants, the box to sample (``core.parameter_space``, tier A, or one's
own ranges), the method and the metrics (``study``); points are drawn by ``scipy.stats.qmc`` or
SALib (``sampling``); each chunk of sets is screened in frozen time, one row per set and
variant (``screen``), on ``dask.distributed`` (``run``), and stored as it arrives in Parquet
(``store``), so a study resumes where it stopped. ``analysis`` turns the rows into the
answer: per variant, how often and how much of the cycle is stable, the headline ordering, the
parameters the successes share, Sobol or Morris indices (SALib); ``optimise`` searches the
best set of one variant inside a plausibility tier (``scipy.optimize.differential_evolution``).
"""
from kneestab.studies.explore.run import RunInfo, explore
from kneestab.studies.explore.store import read_rows, read_store_study
from kneestab.studies.explore.study import Study, StudyError, read_study, study_from_dict

__all__ = ["RunInfo", "Study", "StudyError", "explore", "read_rows", "read_store_study",
           "read_study", "study_from_dict"]
