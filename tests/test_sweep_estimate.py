"""The sweep time estimate's statement (issue 23, item 2); its agreement with the clock is a benchmark.

``docs/sweeps.md`` promises that the dry run's estimate and the run's own (printed before its first point) are
each within a factor 2 of the run's wall time. That is a statement about this machine's speed and load, so it
is measured by ``python tools/bench_sweep_estimate.py`` (every shipped sweep as a user types it; the project's
rule: speed is checked by benchmarks, never by timed tests). Here: the shipped sweeps are there, and both the
dry run and the run state their estimate as one line of the same form, which the benchmark parses.
"""

from __future__ import annotations

import importlib.util
import sys

from nrftc.cli import main

from .conftest import ROOT
from .test_sweep_local import TINY, _write

_spec = importlib.util.spec_from_file_location("bench_sweep_estimate", ROOT / "tools" / "bench_sweep_estimate.py")
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
sys.modules["bench_sweep_estimate"] = bench
_spec.loader.exec_module(bench)


def test_shipped_sweeps_are_there():
    assert {p.stem for p in bench.SHIPPED} >= {"paper_mass_gain", "paper_light_arm_gains", "robustness_two_link"}


def test_the_dry_run_and_the_run_state_the_estimate_alike(tmp_path, capsys):
    f = _write(tmp_path / "s.yaml", TINY)
    assert main(["sweep", str(f), "--dry-run", "--workers", "1"]) == 0
    dry = capsys.readouterr().out
    assert main(["sweep", str(f), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    run = capsys.readouterr().out
    for text in (dry, run):
        line = next(ln for ln in text.splitlines() if "estimated" in ln)
        assert line.split("; ", 1)[1].startswith("estimated ") and " points x " in line and " on one core " in line
        assert bench.estimate(text) > 0
    assert bench.ESTIMATE.search(dry).group(2) == bench.ESTIMATE.search(run).group(2) == "1"  # type: ignore[union-attr]


def test_the_benchmark_reads_an_estimate_of_minutes():
    assert bench.estimate("f.yaml: 4 points valid; estimated 156 s (3 min) in all on 1 local workers: ...") == 156
    assert bench.estimate("f.yaml: 4 points valid; estimated 15.2 s in all on 2 local workers: ...") == 15.2
