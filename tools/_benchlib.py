"""Shared helpers of the benchmark tools: interleaved timing rounds and the perf floor's location.

Not part of the toolkit. The machine these run on is shared and its speed drifts several-fold:
every figure that counts is a ratio of timings taken side by side, interleaved round by round.
"""

from __future__ import annotations

import importlib.util
import os
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def shown_path(p: Path | None) -> str:
    """``p`` relative to the working folder when it can be (so printed tables name no machine's paths)."""
    if p is None:
        return "not found"
    try:
        return os.path.relpath(p)
    except ValueError:  # another drive
        return str(p)


#: ``--floor`` help of the benchmarks that can also time the optional perf floor
FLOOR_HELP = (
    "an optional external comparator, the perf floor's folder (ctrl.py, models.py, bench_ctrl_sim.py); default: "
    "$NRFTC_PERF_FLOOR or a shared/perf-floor folder beside the checkout if there is one; 'none': skip it"
)


def floor_dir(given: str | None = None) -> Path | None:
    """The perf floor's folder (``ctrl.py``, ``models.py``), an optional comparator outside this repository.

    ``given`` (``--floor DIR``; ``"none"`` skips the floor), else ``$NRFTC_PERF_FLOOR``, else a
    ``shared/perf-floor`` folder next to the checkout or one level up; None if there is none (the
    benchmarks then skip its columns and say so in one line, :func:`floor_note`).

    Raises:
        SystemExit: ``given`` is a folder without the floor's ``ctrl.py``.
    """
    if given is not None and given.lower() == "none":
        return None
    if given is not None:
        if not (Path(given) / "ctrl.py").is_file():
            raise SystemExit(
                f"--floor {given}: no perf floor there (expected {Path(given) / 'ctrl.py'}); 'none' skips it"
            )
        return Path(given)
    cands = [os.environ.get("NRFTC_PERF_FLOOR")]
    cands += [str(p / "shared" / "perf-floor") for p in (ROOT.parent, ROOT.parent.parent)]
    for c in cands:
        if c and (Path(c) / "ctrl.py").is_file():
            return Path(c)
    return None


def floor_note(folder: Path | None) -> str | None:
    """The one line a benchmark prints when it runs without the perf floor (None when it has it)."""
    if folder is not None:
        return None
    return (
        "note: no perf floor folder (an optional external comparator: --floor DIR or $NRFTC_PERF_FLOOR): "
        "its columns are skipped"
    )


def load_floor(folder: Path) -> tuple[ModuleType, ModuleType, ModuleType]:
    """Import the floor's ``ctrl``, ``models`` and ``bench_ctrl_sim`` modules from ``folder``."""
    sys.path.insert(0, str(folder))
    mods = []
    for name in ("ctrl", "models", "bench_ctrl_sim"):
        spec = importlib.util.spec_from_file_location(f"_floor_{name}", folder / f"{name}.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod  # the floor's modules import each other by their plain names
        spec.loader.exec_module(mod)
        mods.append(mod)
    return mods[0], mods[1], mods[2]


def interleaved(fns: Sequence[Callable[[], object]], rounds: int) -> list[list[float]]:
    """Run each zero-argument function once per round, in turn, ``rounds`` times.

    Returns:
        ``times[i]``: the wall times [s] of ``fns[i]``, one per round.
    """
    times: list[list[float]] = [[] for _ in fns]
    pc = time.perf_counter
    for _ in range(rounds):
        for i, fn in enumerate(fns):
            t0 = pc()
            fn()
            times[i].append(pc() - t0)
    return times


def ratio(a: list[float], b: list[float]) -> float:
    """Median over rounds of a[r] / b[r]: the side-by-side ratio, robust to the machine's drift."""
    return statistics.median(x / y for x, y in zip(a, b))


def load_average() -> str:
    """The 1-minute load average, as text ("?" where unknown)."""
    try:
        return f"{os.getloadavg()[0]:.1f}"
    except OSError:  # pragma: no cover
        return "?"


#: the C++ floor's arm names (its JSON keys) by the benchmarks' arm names and by the number of joints
CXX_ARMS = {"two_link": "planar2", "ur5": "ur5", "panda": "panda", 2: "planar2", 6: "ur5", 7: "panda"}


class CxxFloor:
    """The perf floor's C++ build (``<floor>/cxx/``: the same tight step and 10 s RK4 loop on Pinocchio's C++ API),
    an optional comparator: built once by its ``run.sh`` (minutes; g++ and the ``pin`` wheel's headers), then
    its binary run once per timing round, so its figures are measured side by side with the toolkit's.

    Args:
        work: the build folder (the binary ``floor`` and its exported ``models/``).
    """

    def __init__(self, work: Path):
        self.work = work

    @classmethod
    def find(cls, folder: Path | None) -> tuple[CxxFloor | None, str | None]:
        """The built C++ floor of the perf floor's ``folder``, or None and the one line saying why not (None too
        when there is no perf floor folder at all: :func:`floor_note` has said so)."""
        import shutil
        import subprocess

        if folder is None:
            return None, None
        script = folder / "cxx" / "run.sh"
        if not script.is_file():
            return None, "note: no C++ floor (the perf floor's cxx/run.sh): its columns are skipped"
        if shutil.which("g++") is None or shutil.which("bash") is None:
            return None, "note: the C++ floor needs g++ and bash to build: its columns are skipped"
        work = Path(os.environ.get("NRFTC_CXX_FLOOR_DIR") or Path.home() / ".cache" / "nrftc" / "cxx-floor")
        env = {**os.environ, "NRFTC_CXX_FLOOR_DIR": str(work), "PYTHON": sys.executable}
        if not (work / "floor").is_file():
            print(f"building the C++ floor into {work} (once: minutes) ...", file=sys.stderr, flush=True)
        try:  # it builds if needed, exports the arms, then times one step: the build is what is wanted here
            done = subprocess.run(["bash", str(script), "1"], env=env, capture_output=True, text=True, timeout=1800)
        except subprocess.TimeoutExpired:
            return None, "note: the C++ floor did not build within 30 minutes: its columns are skipped"
        if done.returncode != 0 or not (work / "floor").is_file():
            why = (done.stderr.strip().splitlines() or ["no output"])[-1]
            return None, f"note: the C++ floor did not build ({why}): its columns are skipped"
        return cls(work), None

    def measure(self, steps: int) -> dict[str, dict[str, float]]:
        """One run of the binary: per arm (``planar2``, ``ur5``, ``panda``) ``step_us`` (median over ``steps``
        steps) [us] and ``run_s``, the wall time of its 10 s RK4 closed loop [s]."""
        import json
        import subprocess

        out = subprocess.run([str(self.work / "floor"), str(self.work / "models"), str(steps)], capture_output=True,
                             text=True, check=True, timeout=600).stdout  # fmt: skip
        return json.loads(out.strip().splitlines()[-1])
