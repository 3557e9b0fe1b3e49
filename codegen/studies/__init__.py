"""Robustness studies: Monte Carlo and design sweeps over a design's uncertain quantities.

:func:`run_study` samples the axes (:mod:`~codegen.studies.sampling`), runs every point in
closed loop on the nonlinear plant for each shaper case (:mod:`~codegen.studies.runs`), in
this process, local processes or on a Dask cluster (:mod:`~codegen.studies.executors`), and
writes one row per run (:mod:`~codegen.studies.store`). Engines only: no command line here.
"""

from codegen.studies.study import SHAPER_CASES, StudyResult, run_study

__all__ = ["run_study", "StudyResult", "SHAPER_CASES"]
