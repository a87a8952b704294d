"""Both paths of the control step give the same bits: every shipped config, shortened, with ``NRFTC_JIT=0`` and ``1``.

The plain path runs the stage functions of :mod:`nrftc.kernels.stages` as Python, the compiled path numba's
compilation of the same functions (and the plant step its kernel or NumPy, already bit-identical): every array
of every controller's ``.npz`` log must be equal, signed zeros and NaN payloads included.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import nrftc
from nrftc import kernels

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted(p.stem for p in (ROOT / "configs").glob("*.yaml"))
#: long enough for every controller to leave the start transient and (where a config has one) to meet its push
SHORT = ["sim.T=0.6"]


def _run(config: str, out: Path, jit: bool, monkeypatch: pytest.MonkeyPatch) -> dict[str, dict[str, np.ndarray]]:
    """The arrays of every controller's log of ``config`` run shortened with the kernels on or off."""
    monkeypatch.setenv("NRFTC_JIT", "1" if jit else "0")
    kernels.jit_enabled.cache_clear()
    try:
        res = nrftc.run_experiment(
            ROOT / "configs" / f"{config}.yaml", out, overrides=SHORT, html=False, figures=False, progress=False
        )
    finally:
        monkeypatch.delenv("NRFTC_JIT")
        kernels.jit_enabled.cache_clear()
    logs = {}
    for npz in sorted(res.run_dir.glob("*.npz")):
        with np.load(npz) as z:
            logs[npz.stem] = {k: z[k] for k in z.files}
    return logs


def test_every_shipped_config_is_found():
    assert {"paper_table2", "paper_realistic", "panda_figure8", "ur5_circle_pose"} <= set(CONFIGS)


@pytest.mark.slow
@pytest.mark.parametrize("config", CONFIGS)
def test_a_shipped_config_gives_the_same_logs_compiled_and_plain(config, tmp_path, monkeypatch):
    fast = _run(config, tmp_path / "jit1", True, monkeypatch)
    plain = _run(config, tmp_path / "jit0", False, monkeypatch)
    assert fast and sorted(fast) == sorted(plain)
    differ = []
    for name in fast:
        assert sorted(fast[name]) == sorted(plain[name]), name
        for key, a in fast[name].items():
            b = plain[name][key]
            if not (a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b) and a.tobytes() == b.tobytes()):
                differ.append(f"{name}.{key}")
    assert not differ, f"{config}: logs differ in {differ}"
