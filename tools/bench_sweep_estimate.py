"""The sweep time estimate against the clock, on the shipped sweeps (the promise of ``docs/sweeps.md``).

    python tools/bench_sweep_estimate.py [--only NAME] [--json out.json]

Each shipped sweep (``configs/sweeps/*.yaml``) is estimated by ``nrftc sweep FILE --dry-run``, then run by
``nrftc sweep FILE --out DIR``, both as a user types them (their own processes, in a scratch folder). The
promise: the dry run's estimate and the run's own (printed before its first point) are each within a factor
2 of the run's wall time. The estimate is for the machine's load at its time (``nrftc.sweep.estimate``'s
core share); a sweep during which the 1-minute load average changed by more than half is reported as
``load changed`` instead of judged. Exit 1 if a judged sweep is outside the factor, else 0. Run it alone: it
times the machine. (It was a slow test until 22 Dec 2026; a timed check belongs in a benchmark.)
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "configs" / "sweeps").glob("*.yaml"))
FACTOR = 2.0
"""The promised agreement of estimate and wall time: within this factor either way."""
ESTIMATE = re.compile(r"estimated ([0-9.e+]+) s (?:\([^)]*\) )?in all on (\d+) local workers: ")
"""The estimate line both the dry run and the run print."""


def nrftc(*args: str, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    """``python -m nrftc ARGS`` in ``cwd`` (this checkout first on the path): the process and its wall time [s]."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "nrftc", *args], capture_output=True, text=True, env=env, cwd=cwd,
                       timeout=1800)  # fmt: skip
    return r, time.monotonic() - t0


def estimate(text: str) -> float:
    """The estimated wall time [s] of an ``nrftc sweep`` output; ValueError if it printed none."""
    m = ESTIMATE.search(text)
    if m is None:
        raise ValueError(f"no estimate line in: {text[-500:]!r}")
    return float(m.group(1))


def measure(sweep: Path) -> dict:
    """One shipped sweep estimated and run: the figures (seconds, load averages) and the verdict."""
    with tempfile.TemporaryDirectory() as tmp:
        load_before = os.getloadavg()[0]
        dry, _ = nrftc("sweep", str(sweep), "--dry-run", cwd=Path(tmp))
        if dry.returncode:
            raise SystemExit(f"{sweep.name}: the dry run exited {dry.returncode}: {dry.stderr.strip()[-300:]}")
        run, wall = nrftc("sweep", str(sweep), "--out", str(Path(tmp) / "out"), cwd=Path(tmp))
        if run.returncode:
            raise SystemExit(f"{sweep.name}: the run exited {run.returncode}: {run.stderr.strip()[-300:]}")
        load_after = os.getloadavg()[0]
    before, during = estimate(dry.stdout), estimate(run.stdout)
    lo, hi = sorted((load_before, load_after))
    if hi > 2.0 and hi > 1.5 * max(lo, 1.0):
        verdict = "load changed"
    else:
        ok = all(wall / FACTOR <= est <= wall * FACTOR for est in (before, during))
        verdict = "ok" if ok else f"outside the factor {FACTOR:g}"
    return {"sweep": sweep.stem, "dry_run": before, "run": during, "wall": wall, "load_before": load_before,
            "load_after": load_after, "verdict": verdict}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """The command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="only the shipped sweep of this name (its file's stem)")
    ap.add_argument("--json", type=Path, help="also write the rows here")
    args = ap.parse_args(argv)
    sweeps = [s for s in SHIPPED if not args.only or s.stem == args.only]
    if not sweeps:
        print(f"--only {args.only}: no such shipped sweep; valid: {', '.join(s.stem for s in SHIPPED)}",
              file=sys.stderr)  # fmt: skip
        return 2
    print("| sweep | `--dry-run` says | the run says | wall time | wall / estimate (dry run / run) | "
          "load before, after | verdict |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    rows = []
    for sweep in sweeps:
        r = measure(sweep)
        rows.append(r)
        print(f"| `{sweep.name}` | {r['dry_run']:.0f} s | {r['run']:.0f} s | {r['wall']:.0f} s | "
              f"{r['wall'] / r['dry_run']:.2f} / {r['wall'] / r['run']:.2f} | "
              f"{r['load_before']:.1f}, {r['load_after']:.1f} | {r['verdict']} |", flush=True)  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 1 if any(r["verdict"].startswith("outside") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
