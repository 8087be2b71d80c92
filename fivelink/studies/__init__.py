"""Studies at population scale: a declarative study file (:mod:`~fivelink.studies.spec`), task
kinds (:mod:`~fivelink.studies.kinds`), executors (:mod:`~fivelink.studies.executors`: local,
Dask) and a labelled, resumable Zarr store of the results (:mod:`~fivelink.studies.store`).

    spec = load_study("study.toml")
    report = run_study(spec, "out.zarr", executor=DaskExecutor(workers=2))
    ds = open_results("out.zarr")          # xarray.Dataset
"""

from __future__ import annotations

from .chunk import run_chunk
from .executors import (
    EXECUTORS,
    DaskExecutor,
    Executor,
    Job,
    LocalExecutor,
    executor_for,
    executor_names,
    register_executor,
)
from .kinds import Layout
from .registry import KINDS
from .run import RunReport, open_results, run_study, study_layout
from .spec import TEMPLATE, MonteCarlo, ScenarioSpec, StudySpec, load_study, parse_study
from .status import FLAG_MEANINGS, NOT_COMPUTED

__all__ = [
    "EXECUTORS",
    "FLAG_MEANINGS",
    "KINDS",
    "NOT_COMPUTED",
    "TEMPLATE",
    "DaskExecutor",
    "Executor",
    "Job",
    "Layout",
    "LocalExecutor",
    "MonteCarlo",
    "RunReport",
    "ScenarioSpec",
    "StudySpec",
    "executor_for",
    "executor_names",
    "register_executor",
    "load_study",
    "open_results",
    "parse_study",
    "run_chunk",
    "run_study",
    "study_layout",
]
