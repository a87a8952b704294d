"""Bit-identity of the shipped configs against stored fixtures (tools/regression_fixtures.py).

Every field of ``metrics.json`` but ``wall_time`` and every array of every ``.npz`` log must
equal what the fixture recorded, with the kernels on and off (``NRFTC_JIT=1`` and ``0``: both paths
run the same stage functions, so one set of fixtures holds for both). Regenerate the fixtures only on purpose, with
``python tools/regression_fixtures.py --write``, and say why in the commit.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from nrftc import kernels

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("regression_fixtures", ROOT / "tools" / "regression_fixtures.py")
assert _spec is not None and _spec.loader is not None
rf = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rf)


@pytest.fixture(params=["1", "0"], ids=["compiled", "plain"])
def jit_mode(request, monkeypatch):
    """Run with the kernels on (``NRFTC_JIT=1``) and off (``0``: the same stage functions in plain Python)."""
    monkeypatch.setenv("NRFTC_JIT", request.param)
    kernels.jit_enabled.cache_clear()
    yield request.param
    monkeypatch.delenv("NRFTC_JIT")
    kernels.jit_enabled.cache_clear()


@pytest.mark.slow
@pytest.mark.parametrize("config", rf.CONFIGS)
def test_shipped_config_is_bit_identical_to_its_fixture(config, jit_mode):
    if why := rf.version_mismatch():  # last bits are defined only for the libraries they were recorded with
        pytest.skip(f"fixtures {why}; CI installs the recorded ones (.ci/constraints.txt)")
    assert kernels.jit_enabled() == (jit_mode == "1")
    stored = json.loads((rf.FIXTURES / f"{config}.json").read_text())
    assert rf.diff(stored, rf.fingerprint(config)) == []


def test_diff_reports_a_changed_array_and_metric():
    old = {"controllers": {"A": {"arrays": {"q": "aa"}, "metrics": {"rms": [1.0]}}}}
    new = {"controllers": {"A": {"arrays": {"q": "ab", "extra": "cc"}, "metrics": {"rms": [1.5]}}}}
    d = rf.diff(old, new)
    assert any("array 'q' differs" in line for line in d)
    assert any("metric 'rms'" in line for line in d)
    assert rf.diff(old, old) == []
    added = {"controllers": {"A": {"arrays": {"q": "aa"}, "metrics": {"rms": [1.0], "chattering_ap": [2.0]}}}}
    assert rf.diff(old, added) == []  # a metric a later version adds is allowed
    assert any(
        "metric 'rms'" in line for line in rf.diff(old, {"controllers": {"A": {"arrays": {"q": "aa"}, "metrics": {}}}})
    )


def test_ci_installs_the_library_versions_the_fixtures_were_recorded_with():
    """CI's constraints pin exactly the versions in versions.json, so CI compares bits and never skips."""
    recorded = json.loads(rf.VERSIONS.read_text())
    pins = dict(
        line.strip().split("==", 1)
        for line in (ROOT / ".ci" / "constraints.txt").read_text().splitlines()
        if "==" in line and not line.lstrip().startswith("#")
    )
    assert {name: pins.get(name) for name in rf.LIBRARIES} == recorded
