"""Gain tuning: ``nrftc tune TUNE.yaml`` finds robust gains for any arm, with Optuna, on the sweep engine.

``nrftc.run_tune("configs/tune/paper_light_arm.yaml", out_dir="runs/tune/x")`` (or ``nrftc tune FILE``)
validates the tune file and every trial's configs, runs the trials' scenarios on Dask through the sweep
engine's worker, keeps the study in ``study.journal`` (``--resume`` continues it) and writes ``best.yaml``,
``trials.parquet``, ``report.md`` and ``figures/``. See ``docs/tuning.md``.

Modules: :mod:`~nrftc.tune.spec` (the tune file), :mod:`~nrftc.tune.objective` (scenarios, objective,
constraints, the theory start), :mod:`~nrftc.tune.study` (setup, samplers), :mod:`~nrftc.tune.driver` (the loop),
:mod:`~nrftc.tune.outputs` (table, best.yaml, report and figures).
"""

from .driver import run_tune
from .spec import TooManyTrials, TuneError, TuneSpec, load_tune, parse_tune
from .study import TuneDirExists, TuneResult

__all__ = [
    "TooManyTrials",
    "TuneDirExists",
    "TuneError",
    "TuneResult",
    "TuneSpec",
    "load_tune",
    "parse_tune",
    "run_tune",
]
