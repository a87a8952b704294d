#!/usr/bin/env python3
"""Regenerate (on purpose only) or check the bit-identity fixtures of the shipped configs.

For every shipped config in ``configs/`` (the paper cases and the larger arms) it runs
the experiment without figures or replay and records, per controller, every field of
``metrics.json`` but ``wall_time`` and the SHA-256 of every array of the ``.npz`` log
(its dtype, shape and bytes), and in ``versions.json`` the versions of the libraries whose
rounding a run depends on (Pinocchio, NumPy, numba, llvmlite, SciPy). ``tests/test_regression.py``
re-runs the configs and compares bit for bit where those versions match (CI installs them from
``.ci/constraints.txt``); with other versions it skips, saying which differ.

Usage::

    python tools/regression_fixtures.py            # check (exit 1 on any difference)
    python tools/regression_fixtures.py --write    # regenerate tests/fixtures/regression/*.json
    python tools/regression_fixtures.py --configs paper_table2 ur5_circle_pose
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FIXTURES = ROOT / "tests" / "fixtures" / "regression"
CONFIGS = (
    "paper_table2",
    "paper_table3",
    "paper_ftsmc",
    "ur5_circle_pose",
    "ur5_model_error",
    "panda_figure8",
    "z1_position",
    "two_link_singular",
)


#: the libraries whose last bits a run's arithmetic depends on; the fixtures record their versions
LIBRARIES = ("pin", "numpy", "numba", "llvmlite", "scipy")
VERSIONS = FIXTURES / "versions.json"


def library_versions() -> dict[str, str]:
    """The installed versions of :data:`LIBRARIES` (name -> version)."""
    from importlib.metadata import version

    return {name: version(name) for name in LIBRARIES}


def version_mismatch() -> str:
    """Why the fixtures cannot be compared bit for bit here ("" when the libraries match the recorded ones)."""
    if not VERSIONS.is_file():
        return f"{VERSIONS.relative_to(ROOT)} is missing"
    recorded = json.loads(VERSIONS.read_text())
    here = library_versions()
    diffs = [f"{n} {recorded.get(n)} -> {here[n]}" for n in LIBRARIES if recorded.get(n) != here[n]]
    return "" if not diffs else "recorded with other library versions (" + ", ".join(diffs) + ")"


def array_digest(arr: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and C-order bytes (hex)."""
    a = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


def fingerprint(config: str) -> dict:
    """Run ``configs/<config>.yaml`` and return its fingerprint (metrics without wall_time, array digests)."""
    import nrftc

    with tempfile.TemporaryDirectory() as tmp:
        res = nrftc.run_experiment(
            ROOT / "configs" / f"{config}.yaml", out_dir=Path(tmp) / "run", html=False, figures=False, progress=False
        )
        metrics = json.loads((res.run_dir / "metrics.json").read_text())
        out: dict = {"config": config, "controllers": {}}
        for name, mt in metrics.items():
            mt.pop("wall_time", None)
            with np.load(res.run_dir / f"{name}.npz") as z:
                arrays = {k: array_digest(z[k]) for k in sorted(z.files)}
            out["controllers"][name] = {"metrics": mt, "arrays": arrays}
    return out


def diff(old: dict, new: dict) -> list[str]:
    """Human-readable differences between two fingerprints (empty if identical)."""
    out = []
    oc, nc = old["controllers"], new["controllers"]
    if sorted(oc) != sorted(nc):
        return [f"controllers differ: {sorted(oc)} vs {sorted(nc)}"]
    for name in oc:
        # every array of the fixture must be identical; arrays a later version adds are allowed
        for key in sorted(oc[name]["arrays"]):
            if oc[name]["arrays"][key] != nc[name]["arrays"].get(key):
                out.append(f"{name}: array {key!r} " + ("missing" if key not in nc[name]["arrays"] else "differs"))
        # every metric of the fixture must be identical; metrics a later version adds are allowed (as arrays)
        om, nm = oc[name]["metrics"], nc[name]["metrics"]
        for key in sorted(om):
            if json.dumps(om.get(key), sort_keys=True) != json.dumps(nm.get(key), sort_keys=True):
                out.append(f"{name}: metric {key!r}: {om.get(key)!r} -> {nm.get(key)!r}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="regenerate the fixtures (do this only on purpose)")
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS))
    args = ap.parse_args(argv)
    FIXTURES.mkdir(parents=True, exist_ok=True)
    if args.write:
        VERSIONS.write_text(json.dumps(library_versions(), indent=1, sort_keys=True) + "\n")
    elif why := version_mismatch():
        print(f"note: the fixtures were {why}: last bits may differ")
    bad = 0
    for cfg in args.configs:
        fp = fingerprint(cfg)
        path = FIXTURES / f"{cfg}.json"
        if args.write:
            path.write_text(json.dumps(fp, indent=1, sort_keys=True) + "\n")
            print(f"wrote {path.relative_to(ROOT)}")
            continue
        d = diff(json.loads(path.read_text()), fp)
        print(f"{cfg}: {'identical' if not d else 'DIFFERS'}")
        for line in d:
            print(f"  {line}")
        bad += bool(d)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
