"""The sweep time estimate against the clock, on the shipped sweeps (issue 23, item 2).

Each shipped sweep (``configs/sweeps/*.yaml``) is estimated by ``nrftc sweep FILE --dry-run``, then
run by ``nrftc sweep FILE --out DIR``, both as a user types them (their own processes). The
promise tested is the one ``docs/sweeps.md`` makes: the dry run's estimate and the run's own
(printed before its first point) are each within a factor 2 of the run's wall time, and they are
stated the same way. The run times are those of the machine at the time (its other load is part
of the estimate: :func:`nrftc.sweep.estimate.core_share`); a run during which that load changed by more
than half (the 1-minute load average, before the dry run and after the run) is skipped with the two
figures: no estimate made before can foresee it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "configs" / "sweeps").glob("*.yaml"))
#: the promised agreement of estimate and wall time: within a factor 2 either way
FACTOR = 2.0
_ESTIMATE = re.compile(r"estimated ([0-9.e+]+) s in all on (\d+) local workers: ")


def _nrftc(*args: str, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "nrftc", *args], capture_output=True, text=True, env=env, cwd=cwd,
                       timeout=900)  # fmt: skip
    return r, time.monotonic() - t0


def _estimate(text: str) -> float:
    m = _ESTIMATE.search(text)
    assert m, text
    return float(m.group(1))


def test_shipped_sweeps_are_there():
    assert {p.stem for p in SHIPPED} >= {"paper_mass_gain", "paper_light_arm_gains", "robustness_two_link"}


@pytest.mark.slow
@pytest.mark.parametrize("sweep", SHIPPED, ids=lambda p: p.stem)
def test_estimate_is_within_a_factor_2_of_the_wall_time(sweep, tmp_path):
    load_before = os.getloadavg()[0]
    dry, _ = _nrftc("sweep", str(sweep), "--dry-run", cwd=tmp_path)
    assert dry.returncode == 0, dry.stderr
    run, wall = _nrftc("sweep", str(sweep), "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    before, during = _estimate(dry.stdout), _estimate(run.stdout)
    # the same statement: one line of the same form, the same arithmetic, from both
    line = next(ln for ln in run.stdout.splitlines() if "estimated" in ln)
    assert line.split("; ", 1)[1].startswith("estimated ") and " points x " in line and " on one core " in line
    load_after = os.getloadavg()[0]
    lo, hi = sorted((load_before, load_after))
    if hi > 2.0 and hi > 1.5 * max(lo, 1.0):  # the estimate is for the machine's load at its time
        pytest.skip(f"the machine's other load changed from {load_before:.1f} to {load_after:.1f} during the run")
    for est in (before, during):
        assert wall / FACTOR <= est <= wall * FACTOR, (sweep.stem, est, wall, dry.stdout, run.stdout)
