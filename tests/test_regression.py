"""The shipped configs against stored fixtures (tools/regression_fixtures.py), on any CPU.

The fixtures hold each logged array as block means over time and every metric, with a tolerance per figure
derived from the config's measured rounding sensitivity (tools/rounding_sensitivity.py): loose enough for the
last-bit differences another CPU or library build makes (shown here by compiling numba for a generic CPU and by
turning NumPy's optional SIMD kernels off), tight enough that a real change fails (a gain moved by 0.1 %, one
sign flipped in a robust term). Bit-for-bit equality is tested where it is meaningful, inside one machine and
one run: the kernels on against off (``NRFTC_JIT=1`` / ``0``) on the full configs here, and in
tests/test_step_paths.py. Regenerate the fixtures only on purpose, with ``python tools/regression_fixtures.py
--write``, and say why in the commit.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from nrftc.control import kernels

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("regression_fixtures", ROOT / "tools" / "regression_fixtures.py")
assert _spec is not None and _spec.loader is not None
rf = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rf)
rs = rf.rs


def _check(config: str, overrides: list[str] | None = None) -> tuple[list[str], float, str]:
    return rf.compare(config, rf.run_summaries(config, overrides))


@pytest.mark.parametrize("config", rf.CONFIGS)
def test_shipped_config_is_within_tolerance_of_its_fixture(config):
    lines, worst, where = _check(config)
    assert not lines, f"{config} ({rf.recorded_with()}):\n" + "\n".join(lines)
    assert worst < 1.0, where


# --- the check fails where it should ------------------------------------------------------------------------------


def _flipped_axis(s, g, z, c):
    """Eq. (29) with the sign of the integral's increment flipped (a mutation)."""
    sg = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    return c[0] * math.sqrt(abs(s)) * sg - z, z - c[1] * sg


@pytest.fixture
def flipped_term():
    from nrftc.control.robust_terms import ROBUST_TERMS, register_robust_term
    from nrftc.control.robust_terms.super_twisting import SuperTwistingTerm

    class FlippedSuperTwisting(SuperTwistingTerm):
        name = "super_twisting_flipped"
        AXIS = staticmethod(_flipped_axis)

    register_robust_term("super_twisting_flipped", FlippedSuperTwisting)
    yield "super_twisting_flipped"
    ROBUST_TERMS.pop("super_twisting_flipped")


MUTATIONS = {
    "k2 +0.1 %": ["controllers[2].params.k2=11.011"],
    "integral sign flipped": ["controllers[2].robust=super_twisting_flipped"],
}


@pytest.mark.slow
@pytest.mark.parametrize("mutation", list(MUTATIONS))
def test_a_changed_behaviour_fails_the_fixture(mutation, flipped_term, capsys):
    lines, worst, where = _check("paper_table2", MUTATIONS[mutation])
    assert lines and worst > 1.0
    assert all(line.startswith("NRFTC:") for line in lines), lines  # the other controllers still hold
    with capsys.disabled():
        print(f"\n[margin] mutation {mutation}: worst figure {worst:.3g} x its tolerance ({where})")


def test_compare_catches_shape_label_nan_and_metric_changes():
    base = rs.summarize(
        {"q": np.arange(10.0).reshape(5, 2), "ok": np.ones(5, bool), "status": np.array("ok")},
        {"rms": [1.0, 2.0], "effort": {"rms": 3.0}, "zero": 0, "axes": ["x", "y"], "wall_time": 9.0},
    )
    assert rs.relative_differences(base, base) == {
        "arrays": {"q": pytest.approx(np.zeros(2)), "ok": pytest.approx(np.zeros(1))},
        "metrics": {"rms[0]": 0.0, "rms[1]": 0.0, "effort.rms": 0.0, "zero": 0.0},
        "mismatch": [],
    }

    def changed(**kw):
        arrays = {"q": np.arange(10.0).reshape(5, 2), "ok": np.ones(5, bool), "status": np.array("ok")}
        metrics = {"rms": [1.0, 2.0], "effort": {"rms": 3.0}, "zero": 0, "axes": ["x", "y"]}
        for k, v in kw.items():
            (arrays if k in arrays else metrics)[k] = v
        return rs.relative_differences(base, rs.summarize(arrays, metrics))

    q = np.arange(10.0).reshape(5, 2)
    q[2, 1] = np.nan
    assert math.isinf(changed(q=q)["arrays"]["q"][1]) and changed(q=q)["arrays"]["q"][0] == 0
    assert changed(q=np.arange(12.0).reshape(6, 2))["mismatch"]
    assert changed(status=np.array("diverged"))["mismatch"]
    assert changed(axes=["x", "z"])["mismatch"]
    assert math.isinf(changed(zero=1e-300)["metrics"]["zero"])
    assert changed(effort={"rms": 3.3})["metrics"]["effort.rms"] == pytest.approx(0.1)


def test_fixtures_record_the_libraries_and_the_cpu_they_were_written_with():
    recorded = json.loads(rf.VERSIONS.read_text())
    assert set(recorded["libraries"]) == set(rf.LIBRARIES)
    assert {"cpu", "arch", "numba_target", "numpy_simd"} <= set(recorded["machine"])
    for config in rf.CONFIGS:  # every tolerance is the recorded sensitivity times the margin, at least the floor
        doc = json.loads((rf.FIXTURES / f"{config}.json").read_text())
        for c in doc["controllers"].values():
            for a in c["arrays"].values():
                assert np.allclose(a["tol"], np.maximum(doc["margin"] * np.array(a["sensitivity"]), doc["floor"]))


# --- bits where they are meaningful: one machine, one run ---------------------------------------------------------


#: the arms whose plain (uncompiled) step costs about a millisecond: their bit-for-bit check runs the first 5 s of
#: the config (the human force's start at t = 4 s and a second of it; the disturbance from t = 0), not 10 s: about
#: 80 s per config less in the slow set. The compiled run's full length is checked against the fixtures in the
#: fast set, and equal bits over the first 5 s mean the same operations ran in the same order on every path the
#: law took.
PLAIN_T = {"ur5_circle_pose": 5.0, "ur5_model_error": 5.0, "panda_figure8": 5.0}


def _raw(config: str, jit: str, monkeypatch, overrides: tuple[str, ...] = ()) -> dict:
    import nrftc

    monkeypatch.setenv("NRFTC_JIT", jit)
    kernels.jit_enabled.cache_clear()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            res = nrftc.run_experiment(
                ROOT / "configs" / f"{config}.yaml",
                out_dir=Path(tmp) / "r",
                overrides=overrides,
                html=False,
                figures=False,
                progress=False,
            )
            metrics = json.loads((res.run_dir / "metrics.json").read_text())
            out = {"metrics": {k: {m: v for m, v in mt.items() if m != "wall_time"} for k, mt in metrics.items()}}
            for name in metrics:
                with np.load(res.run_dir / f"{name}.npz") as z:
                    out[name] = {k: z[k] for k in z.files}
    finally:
        monkeypatch.delenv("NRFTC_JIT")
        kernels.jit_enabled.cache_clear()
    return out


@pytest.mark.slow
@pytest.mark.parametrize("config", rf.CONFIGS)
def test_plain_step_equals_compiled_bit_for_bit_on_the_shipped_config(config, monkeypatch):
    sets = (f"sim.T={PLAIN_T[config]}",) if config in PLAIN_T else ()
    plain, compiled = _raw(config, "0", monkeypatch, sets), _raw(config, "1", monkeypatch, sets)
    assert plain["metrics"] == compiled["metrics"]
    for name in compiled["metrics"]:
        assert sorted(plain[name]) == sorted(compiled[name])
        for key, arr in compiled[name].items():
            assert np.array_equal(plain[name][key], arr, equal_nan=arr.dtype.kind == "f"), (name, key)
    if not sets:  # the whole config: the fixture holds for the plain step too
        runs = {name: rs.summarize(plain[name], plain["metrics"][name]) for name in compiled["metrics"]}
        assert rf.compare(config, runs)[0] == []


# --- another instruction set on this machine ----------------------------------------------------------------------


def _variant_env(variant: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_CPU", "NPY_DISABLE"))}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    if variant == "numba generic CPU":
        env["NUMBA_CPU_NAME"] = "generic"
    else:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

        optional = [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]
        if not optional:
            pytest.skip("this CPU runs NumPy's baseline kernels only: there is no optional feature to turn off")
        env["NPY_DISABLE_CPU_FEATURES"] = " ".join(optional)
    return env


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["numba generic CPU", "numpy baseline kernels"])
def test_fixtures_hold_for_another_instruction_set(variant, capsys):
    env = _variant_env(variant)
    probe = "import sys; sys.path.insert(0, 'tools'); import regression_fixtures as rf, json; " \
            "print(json.dumps(rf.machine()))"  # fmt: skip
    target = json.loads(subprocess.run([sys.executable, "-c", probe], env=env, cwd=ROOT, capture_output=True,
                                       text=True, check=True).stdout)  # fmt: skip
    if variant == "numba generic CPU":
        assert target["numba_target"] == "generic"
    else:
        assert target["numpy_simd"] == "baseline"
    out = subprocess.run(
        [sys.executable, "tools/regression_fixtures.py", "--json"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=1800,
    )  # fmt: skip
    rows = [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]
    assert [r["config"] for r in rows] == list(rf.CONFIGS), out.stderr[-2000:]
    worst = max(rows, key=lambda r: r["worst"])
    with capsys.disabled():
        print(f"\n[margin] {variant} ({target}): worst figure {worst['worst']:.3g} x its tolerance "
              f"({worst['config']}: {worst['where']})")  # fmt: skip
    assert out.returncode == 0 and worst["worst"] < 1.0, out.stdout
