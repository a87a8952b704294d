"""What a sweep tells its user is true (issue 23): exit codes, thresholds, lazy points and memory, figures.

The estimate against the clock is a benchmark: ``tools/bench_sweep_estimate.py``.
"""

from __future__ import annotations

import itertools
import json
import math
import resource
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from nrftc.cli import main
from nrftc.sweep import SweepError, parse_sweep, run_sweep
from nrftc.sweep import execute as ex
from nrftc.sweep.estimate import Estimate, core_share, memory_estimate
from nrftc.sweep.figures import axis_label, boundary_segments, metric_label
from nrftc.sweep.points import Combinations, expand, iter_points, prepare, resolve_points, sample_ids
from nrftc.sweep.results import load_results

from .test_sweep_local import ROOT, _write
from .test_sweep_local import TINY as LOCAL_TINY

TINY = {
    **LOCAL_TINY,
    "controllers": ["NRFTC"],
    "axes": [
        {"key": "robot.model_error.mass_scale", "name": "mass_scale", "values": [0.5, 1.0]},
        {"key": "controllers[NRFTC].params.k2", "name": "k2", "values": [5.0, 11.0, 20.0], "unit": "m/s^3"},
    ],
}


# --- item 7: an output folder that cannot be written: exit 2, `cannot write`, as `nrftc run` ---------------------
@pytest.mark.parametrize("where", ["/proc/sw", "file"])
def test_unwritable_out_is_exit_2_cannot_write(tmp_path, capsys, where):
    f = _write(tmp_path / "s.yaml", TINY)
    if where == "file":
        (tmp_path / "blocker").write_text("x")
        out = str(tmp_path / "blocker" / "sw")
    else:
        out = where
    assert main(["sweep", str(f), "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "cannot write: " in err and err.startswith(f"nrftc: error: {out}"), err


# --- item 14: a success threshold nothing can meet --------------------------------------------------------------
@pytest.mark.parametrize(
    ("success", "needle"),
    [
        ({"max_abs_after": -1}, "nothing can meet it: max_abs_after is >= 0 [m]"),
        ({"rms.x": {"max": -0.1}}, "nothing can meet it"),
        ({"chattering_hf": {"min": 1.5}}, "fraction in [0, 1]"),
        ({"settling_time": {"min": 2.0, "max": 1.0}}, "min 2 is above max 1"),
    ],
)
def test_a_threshold_nothing_can_meet_is_refused(tmp_path, capsys, success, needle):
    with pytest.raises(SweepError, match=r"nothing can meet it"):
        parse_sweep({**TINY, "success": success})
    f = _write(tmp_path / "s.yaml", {**TINY, "success": success})
    assert main(["sweep", str(f), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "success." in err, err


def test_a_metric_the_task_does_not_have_is_refused(tmp_path):
    spec = parse_sweep({**TINY, "success": {"orientation_error_max_after": 0.1}})  # the task is xy
    with pytest.raises(SweepError, match=r"the task \(x, y\) has no orientation_error_max_after"):
        prepare(spec, tmp_path)


def test_an_axis_without_a_unit_is_a_warning_before_work(tmp_path, capsys):
    # a controller parameter takes its declared unit (no warning); a key nrftc knows no unit for is warned about
    axes = [
        {"key": "controllers[NRFTC].params.k2", "name": "k2", "values": [5.0, 11.0]},
        {"key": "output.transient", "name": "transient", "values": [0.05, 0.1]},
    ]
    f = _write(tmp_path / "s.yaml", {**TINY, "axes": axes})
    assert main(["sweep", str(f), "--dry-run"]) == 0
    err = capsys.readouterr().err
    assert "axes[1].unit: no unit known for output.transient" in err and len(err.splitlines()) == 1, err


def test_an_exact_zero_bound_is_a_warning_before_work(tmp_path, capsys):
    f = _write(tmp_path / "s.yaml", {**TINY, "success": {"max_abs_after": 0, "torque_saturated_steps": 0}})
    assert main(["sweep", str(f), "--dry-run"]) == 0
    err = capsys.readouterr().err
    assert "success.max_abs_after: <= 0 is met only by an exact zero" in err
    assert "torque_saturated_steps" not in err  # a count of steps may well be 0


# --- item 12: lazy points, a memory estimate before work ----------------------------------------------------------
def test_lazy_combinations_and_points_equal_the_full_expansion(tmp_path):
    spec = parse_sweep({**TINY, "repeats": 2})
    combos = Combinations(spec)
    grid = [dict(zip(("mass_scale", "k2"), c)) for c in itertools.product([0.5, 1.0], [5.0, 11.0, 20.0])]
    assert len(combos) == 6 and [combos[k] for k in range(6)] == grid and combos[-1] == grid[-1]
    prep = prepare(spec, tmp_path)
    full = expand(prep)
    assert [p.__dict__ for p in iter_points(prep)] == [p.__dict__ for p in full]
    some = list(iter_points(prep, [0, 7, 11]))
    assert [p.__dict__ for p in some] == [full[i].__dict__ for i in (0, 7, 11)]
    resolve_points(prep, full)
    assert all(p.steps == 200 for p in full)  # sim.T 0.2 s / control_dt 1 ms
    latin = parse_sweep({**TINY, "mode": "latin", "samples": 5, "axes": [{"key": "sim.T", "uniform": [0.1, 0.2]}]})
    lz = Combinations(latin)
    assert [lz[k] for k in range(5)] == list(lz) and len({c["sim.T"] for c in lz}) == 5
    ids = sample_ids(10**9, 5)
    assert ids[0] == 0 and ids[-1] == 10**9 - 1 and len(ids) == 5
    assert all(abs((b - a) - (10**9 - 1) / 4) <= 1 for a, b in itertools.pairwise(ids))
    assert sample_ids(3, 200) == [0, 1, 2]


def _huge(tmp_path: Path) -> Path:
    units = {"k1": "m^(1/2)/s^2", "k2": "m/s^3", "Kf": "1"}  # k1: s in m (NFTSM surface, eq. 12)
    axes = [
        {"key": f"controllers[NRFTC].params.{k}", "linspace": [5.0, 20.0, 1000], "unit": u} for k, u in units.items()
    ]
    return _write(tmp_path / "huge.yaml", {**TINY, "axes": axes, "set": {"sim.T": 0.5}})


@pytest.mark.slow
def test_a_billion_point_dry_run_counts_under_a_3_gb_address_space(tmp_path):
    f = _huge(tmp_path)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

    r = subprocess.run(
        [sys.executable, "-m", "nrftc", "sweep", str(f), "--dry-run", "--yes"],
        preexec_fn=limit,
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert "1000000000 points (200 of them, spread evenly, valid)" in r.stdout, r.stdout
    assert "1000000000 points x" in r.stdout  # the estimate covers every point
    assert "the run would be refused" in r.stderr  # the results table of 1e9 rows would not fit


@pytest.mark.slow
def test_a_run_that_would_not_fit_in_memory_is_refused_before_work(tmp_path, capsys):
    f = _huge(tmp_path)
    out = tmp_path / "out"
    assert main(["sweep", str(f), "--yes", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "GiB" in err and "more than the" in err and "split the sweep" in err, err
    assert not out.exists()  # nothing written
    need = memory_estimate(parse_sweep(yaml.safe_load(f.read_text())), 1, 2)
    assert need.rows == 10**9 and need.table > 10**12


@pytest.mark.slow
def test_a_large_sweep_streams_its_batches_and_gives_the_same_table(tmp_path, monkeypatch):
    """Above POINT_LIMIT the points are built batch by batch (a sample validated first): same rows, same hashes."""
    whole = run_sweep(TINY, tmp_path / "whole", workers=1, progress=False, report=False)
    monkeypatch.setattr(ex, "POINT_LIMIT", 2)
    monkeypatch.setattr(ex, "VALIDATE_SAMPLE", 2)
    streamed = run_sweep(TINY, tmp_path / "streamed", workers=1, progress=False, report=False, yes=True)
    assert streamed.status == "complete" and streamed.n_run == 6 and streamed.n_checked == 2
    a, _ = load_results(tmp_path / "whole")
    b, _ = load_results(tmp_path / "streamed")
    drop = ("wall_time", "worker")
    for ra, rb in zip(a, b, strict=True):
        for k in ra:
            if k not in drop:
                same = ra[k] == rb[k] or (isinstance(ra[k], float) and math.isnan(ra[k]) and math.isnan(rb[k]))
                assert same, k
    assert whole.n_checked == 6
    again = run_sweep(TINY, tmp_path / "streamed", workers=1, progress=False, report=False, yes=True, resume=True)
    assert again.n_run == 0 and again.n_skipped == 6


# --- item 2 (unit part): the estimate's arithmetic ----------------------------------------------------------------
def test_estimate_arithmetic_and_core_share():
    e = Estimate(points=40, per_point=0.5, workers=2, cores=2, before=3.0, finish=1.0, speed=0.5, load=3.0)
    assert e.one_core == 20.0 and e.parallel == 2 and e.wall == 3.0 + 20.0 / (2 * 0.5) + 1.0
    text = e.describe()
    assert text.startswith("estimated 24 s in all on 2 local workers")
    assert "40 points x 0.5 s = 20 s on one core" in text
    assert core_share(2, 2, None) == 1.0 and core_share(2, 2, 1.0) == 1.0
    assert core_share(2, 2, 5.0) == pytest.approx(2 / 6)  # 4 other runnable processes + the 2 workers on 2 cores
    assert Estimate(1, 1.0, 8, 2, 0.0, 0.0).parallel == 1


# --- item 8: the sweep figures --------------------------------------------------------------------------------------
def test_boundary_follows_cell_edges():
    import numpy as np

    works = np.array([[0.0, 1.0, 1.0], [0.0, 0.0, 1.0], [np.nan, 0.0, 1.0]])
    segs = sorted(boundary_segments(works))
    assert segs == sorted(
        [
            ((0.5, -0.5), (0.5, 0.5)),  # row 0 between columns 0 and 1
            ((1.5, 0.5), (1.5, 1.5)),  # row 1 between columns 1 and 2
            ((1.5, 1.5), (1.5, 2.5)),  # row 2 between columns 1 and 2
            ((0.5, 0.5), (1.5, 0.5)),  # column 1 between rows 0 and 1
        ]
    )
    for (x0, y0), (x1, y1) in segs:  # every segment is horizontal or vertical, on a half-integer cell edge
        assert (x0 == x1 and x0 % 1 == 0.5) or (y0 == y1 and y0 % 1 == 0.5)


def test_labels_carry_units():
    assert metric_label("max_abs_after", ("x", "y")) == "max |e| after, worst axis [m]"
    assert metric_label("max_abs_after", ("x", "y"), log10=True) == "log10(max |e| after, worst axis) [log10 m]"
    assert metric_label("max_abs_after", ("x", "rz")) == "max |e| after, worst axis [m or rad]"
    assert metric_label("position_error_max_after", ("x", "y", "z", "rx", "ry", "rz")).endswith("[m]")
    assert axis_label({"column": "link_mass", "key": "urdf.mass"}) == "link_mass [kg]"
    assert axis_label({"column": "force_N", "key": "human_force.amplitude", "unit": "N"}) == "force_N [N]"


def _labels_of_saved_figures(monkeypatch) -> list[dict]:
    from matplotlib.figure import Figure

    seen: list[dict] = []
    save = Figure.savefig

    def spy(self, fname, *a, **k):
        axes = []
        for ax in self.axes:
            axes.append(
                {
                    "x": ax.get_xlabel(),
                    "y": ax.get_ylabel(),
                    "xscale": ax.get_xscale(),
                    "legend": [t.get_text() for t in (ax.get_legend().get_texts() if ax.get_legend() else [])],
                    "hlines": [ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "--"],
                    "colorbar": ax.get_label() == "<colorbar>",
                    "segments": sum(len(c.get_segments()) for c in ax.collections if hasattr(c, "get_segments")),
                }
            )
        seen.append({"file": Path(str(fname)).name, "axes": axes})
        return save(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", spy)
    return seen


@pytest.mark.slow
def test_every_sweep_figure_axis_has_a_unit(tmp_path, monkeypatch):
    from nrftc.sweep.report import render_report

    grid = run_sweep(TINY, tmp_path / "grid", workers=1, progress=False, report=False)
    latin = {
        **TINY,
        "name": "latin",
        "mode": "latin",
        "samples": 4,
        "axes": [
            {"key": "robot.model_error.mass_scale", "name": "mass_scale", "uniform": [0.8, 1.2]},
            {"key": "human_force.amplitude", "name": "force_N", "uniform": [0.0, 11.0]},
        ],
    }
    scat = run_sweep(latin, tmp_path / "latin", workers=1, progress=False, report=False)
    seen = _labels_of_saved_figures(monkeypatch)
    render_report(grid.out_dir)
    render_report(scat.out_dir)
    assert {s["file"] for s in seen} == {"map_NRFTC.png", "scatter_mass_scale.png", "scatter_force_N.png"}
    for fig in seen:
        for ax in fig["axes"]:
            for label in (ax["x"], ax["y"]):
                if label:
                    assert label.endswith("]") and "[" in label, (fig["file"], label)
            assert "max_abs_after" not in ax["x"] + ax["y"]  # declared names, never raw column names
    grid_map = next(s for s in seen if s["file"] == "map_NRFTC.png")
    bars = [a for a in grid_map["axes"] if a["colorbar"]]
    assert len(bars) == 2
    for fig in seen:
        if fig["file"].startswith("scatter_"):
            ax = fig["axes"][0]
            assert ax["xscale"] == "linear"  # uniformly sampled: a linear axis
            assert ax["hlines"] == [0.05]  # the success limit
            assert {"NRFTC", "works", "does not work"} <= set(ax["legend"])
            assert any(t.startswith("success limit 0.05 m") for t in ax["legend"])


@pytest.mark.slow
def test_log_spaced_axes_are_drawn_log(tmp_path, monkeypatch):
    from nrftc.sweep.report import render_report

    one = {**TINY, "name": "one", "axes": [{"key": "controllers[NRFTC].params.k2", "name": "k2",
                                             "logspace": [0, 2, 3], "unit": "m/s^3"}]}  # fmt: skip
    r = run_sweep(one, tmp_path / "one", workers=1, progress=False, report=False)
    seen = _labels_of_saved_figures(monkeypatch)
    render_report(r.out_dir)
    (fig,) = seen
    assert fig["axes"][-1]["x"] == "k2 [m/s^3]" and fig["axes"][-1]["xscale"] == "log"
    assert fig["axes"][0]["hlines"] == [0.05]
    meta = json.loads(json.dumps(load_results(r.out_dir)[1]))
    assert meta["axes"][0]["scale"] == "log" and meta["axes"][0]["unit"] == "m/s^3"


# --- item 9 (sweep part): the documented way to read the table works with what nrftc installs -----------------
def test_the_documented_python_reads_the_results(tmp_path, monkeypatch, capsys):
    import re

    text = (ROOT / "docs" / "sweeps.md").read_text()
    (code,) = re.findall(r"```python\n(.*?)```", text, re.S)
    assert "pandas" not in text  # not installed with nrftc
    data = {
        **TINY,
        "axes": [
            {"key": "urdf.mass", "name": "link_mass", "values": [5.0, 10.0]},
            {"key": "controllers[NRFTC].params.k2", "name": "k2", "values": [11.0], "unit": "m/s^3"},
        ],
    }
    run_sweep(data, tmp_path / "runs" / "mass_gain", workers=1, progress=False, report=False)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "docs/sweeps.md", "exec"), {})
    out = capsys.readouterr().out
    assert "'controller': 'NRFTC'" in out and "success_mean" in out


def test_random_draws_that_would_not_fit_are_refused_even_in_a_dry_run(tmp_path, capsys):
    axes = [{"key": "human_force.amplitude", "name": "force_N", "uniform": [0.0, 11.0]}]
    f = _write(tmp_path / "r.yaml", {**TINY, "mode": "random", "samples": 10**11, "axes": axes})
    assert main(["sweep", str(f), "--dry-run", "--yes"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "the drawn axis values" in err, err


def test_a_recorded_stop_lost_in_a_del_is_not_printed_and_raised_again():
    """The CI flake: SIGTERM landed in pyarrow's ParquetWriter.__del__, so Python printed 'Exception ignored ...
    Traceback' beside the sweep's one line. A recorded stop is now kept quiet there, and raised again."""
    import sys

    from nrftc.core.exceptions import Terminated, check_stop, clear_stop, quiet_lost_stops, request_stop

    seen = []
    before = sys.unraisablehook
    sys.unraisablehook = lambda u: seen.append(type(u.exc_value).__name__)

    class StopsInDel:
        def __del__(self):
            raise request_stop(15, "SIGTERM")

    class FailsInDel:
        def __del__(self):
            raise ValueError("not a stop")

    try:
        with quiet_lost_stops():
            obj = StopsInDel()
            del obj
            other = FailsInDel()
            del other
        with pytest.raises(Terminated, match="SIGTERM"):
            check_stop()  # the waiting loops raise it again
    finally:
        sys.unraisablehook = before
        clear_stop()
    assert seen == ["ValueError"]  # only the stop is kept quiet; anything else still reaches the previous hook
