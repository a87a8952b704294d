"""Every output tells the truth (issue 23, the run side): windows, units, statuses and messages a user reads."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from nrftc.cli import main
from nrftc.core.exceptions import ConfigError
from nrftc.experiment.config import load_experiment
from nrftc.experiment.run import run_experiment
from nrftc.experiment.scorecard import Perturbation, run_scorecard
from nrftc.output.manifest import read_manifest
from nrftc.output.metrics import after_window
from nrftc.output.report import LABEL_COLUMNS

from .conftest import ROOT

PAPER = ROOT / "configs" / "paper_table2.yaml"
T3 = ROOT / "configs" / "paper_table3.yaml"
UNIT = re.compile(r"\[[^\[\]]+\]$")  # a label or header ending with its unit in brackets ([-]: dimensionless)


# --------------------------------------------------------------------------- item 1: short runs


def test_after_window_is_the_whole_run_when_the_run_ends_before_the_transient():
    t = np.linspace(0.0, 1.0, 11)
    mask, start, whole = after_window(t, 2.0)
    assert whole and start == 0.0 and mask.all()
    mask, start, whole = after_window(t, 0.5)
    assert not whole and start == 0.5 and mask.sum() == 6
    assert after_window(t, 1.0)[2]  # one sample at t >= 1 s is no window


def test_a_short_run_says_so_and_reports_the_whole_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(PAPER), "--out", str(out), "--set", "sim.T=1", "--no-html"]) == 0
    text = capsys.readouterr().out
    lines = text.splitlines()
    warned = [ln for ln in lines if ln.startswith("warning:")]
    assert any("sim.T = 1 s" in w and "output.transient = 2 s" in w and "whole run" in w for w in warned), text
    assert any("human_force.t_on = 4 s" in w and "never acts" in w for w in warned), text
    summary = next(ln for ln in lines if ln.startswith("NRFTC: ok"))
    assert "over the whole run (T = 1 s, shorter than the 2 s transient)" in summary and "after 2 s" not in summary
    mt = json.loads((out / "metrics.json").read_text())["NRFTC"]
    assert mt["after_whole_run"] is True and mt["after_from"] == 0.0
    with np.load(out / "NRFTC.npz") as z:  # over the whole run: the max is the initial error
        assert mt["max_abs_after"] == pytest.approx(np.abs(z["e"]).max(axis=0).tolist())
    report = (out / "report.md").read_text()
    assert "'after' columns are over the whole run, T = 1 s" in report


def test_a_run_longer_than_the_transient_keeps_its_window(tmp_path, capsys):
    assert main(["run", str(PAPER), "--out", str(tmp_path / "r"), "--set", "sim.T=2.5", "--no-html"]) == 0
    text = capsys.readouterr().out
    assert "max |e| after 2 s: x=" in text and "whole run" not in text
    assert "warning: human_force.t_on = 4 s" in text


def test_figures_draw_no_window_the_run_does_not_have(tmp_path, monkeypatch):
    """Fig. 4 has no empty 'after' column and Fig. 8 no empty window in a run shorter than both."""
    from nrftc.output import plots

    seen: dict[str, list] = {}
    save = plots.save_figure

    def record(fig, path):
        seen[path.name] = [(ax.get_title(), ax.get_xlabel(), ax.get_ylabel(), len(ax.lines)) for ax in fig.axes]
        seen[path.name + ":title"] = fig._suptitle.get_text() if fig._suptitle else ""
        save(fig, path)

    monkeypatch.setattr(plots, "save_figure", record)
    run_experiment(PAPER, tmp_path / "r", overrides=["sim.T=1"], html=False)
    fig4 = seen["fig4_errors.png"]
    assert len(fig4) == 2 and "before the 2 s transient" in fig4[0][0]  # one column: the whole run
    assert all(n > 0 for *_, n in seen["fig8_control_zoom.png"])
    assert "last 0.5 s of the run" in seen["fig8_control_zoom.png:title"]
    # paper_table2 reproduces Figs. 2-6 only: Figs. 7 and 8 do not claim the paper's
    assert (
        "cf. paper" not in seen["fig7_errors_log.png:title"] and "cf. paper" not in seen["fig8_control_zoom.png:title"]
    )
    assert "cf. paper Fig. 4" in seen["fig4_errors.png:title"]


def test_every_figure_axis_has_a_unit(tmp_path, monkeypatch):
    """Item 8: every axis label of every figure ends with its unit in brackets; Fx is named alike in Figs. 5, 8."""
    from nrftc.output import plots

    labels: dict[str, list[str]] = {}

    def record(fig, path):
        labels[path.name] = [lab for ax in fig.axes for lab in (ax.get_xlabel(), ax.get_ylabel()) if lab]
        assert all(ax.get_ylabel() for ax in fig.axes), path.name  # x is shared: labelled on the bottom row
        assert any(ax.get_xlabel() for ax in fig.axes), path.name

    monkeypatch.setattr(plots, "save_figure", record)
    run_experiment(T3, tmp_path / "r", overrides=["sim.T=4.5"], html=False)
    assert len(labels) == 7
    for name, labs in labels.items():
        for lab in labs:
            assert UNIT.search(lab), f"{name}: {lab!r} has no unit"
    assert [lab for lab in labels["fig5_control.png"] if lab.startswith("Fx_")] == [
        lab for lab in labels["fig8_control_zoom.png"] if lab.startswith("Fx_")
    ]


def _headers(markdown: str) -> list[str]:
    out = []
    lines = markdown.splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.startswith("|") and lines[i + 1].startswith("|---"):
            out += [c.strip() for c in line.strip("|").split("|")]
    return out


def test_every_table_column_has_a_unit_or_is_a_label(tmp_path):
    """Item 8/9: report.md and scorecard.md; units once in the headers, not repeated in the cells."""
    res = run_experiment(PAPER, tmp_path / "r", overrides=["sim.T=2.5"], html=False, figures=False)
    report = (res.run_dir / "report.md").read_text()
    card = run_scorecard(PAPER, tmp_path / "sc", overrides=["sim.T=0.3"], cases=[Perturbation("nominal", "as is")])
    table = card.files[0].read_text()
    for name, text in (("report.md", report), ("scorecard.md", table)):
        heads = _headers(text)
        assert heads, name
        for h in heads:
            assert h in LABEL_COLUMNS or UNIT.search(h), f"{name}: column {h!r} has no unit"
    assert "[m or rad]" not in report and "RMS [m]" in report
    row = next(ln for ln in report.splitlines() if ln.startswith("| NRFTC | x |"))
    assert " m |" not in row  # the unit is in the header, once


# --------------------------------------------------------------------------- item 4: the scorecard


def test_scorecard_manifest_and_console_tell_the_truth(tmp_path):
    said: list[str] = []
    cases = [
        Perturbation("nominal", "as given"),
        Perturbation("mass +20 %", "m", {"robot.model_error.mass_scale": 1.2}),
    ]
    card = run_scorecard(
        T3, tmp_path / "sc", overrides=["sim.T=0.6", "output.transient=0.3"], cases=cases, echo=said.append
    )
    man = read_manifest(tmp_path / "sc")
    assert man["status"] == "complete"
    assert set(man["controllers"]) == {f"{c} [{k.name}]" for c in card.controllers for k in cases}
    assert set(man["controllers"].values()) == {"ok"}
    assert man["started"] <= man["finished"]
    assert len(said) == 2 * len(card.controllers)
    for line in said:
        assert re.search(r": (success|fail) \(RMS e after 0.3 s, worst axis: \S+ m (<=|>) 0.001 m\)$", line), line
        assert "FAIL (ok)" not in line


def test_scorecard_manifest_started_before_the_runs(tmp_path, monkeypatch):
    """The manifest is written before the first simulation: ``started`` is when the work began."""
    from nrftc.experiment import scenario

    seen = []
    real = scenario.Experiment.simulate

    def simulate(self, ctrl, **kw):
        seen.append(read_manifest(tmp_path / "sc"))
        return real(self, ctrl, **kw)

    monkeypatch.setattr(scenario.Experiment, "simulate", simulate)
    run_scorecard(T3, tmp_path / "sc", overrides=["sim.T=0.2"], cases=[Perturbation("nominal", "as is")])
    assert seen and seen[0] is not None and seen[0]["status"] == "running" and seen[0]["controllers"] == {}


# --------------------------------------------------------------------------- item 14: settings that cannot act


def test_a_delay_longer_than_the_run_is_refused():
    with pytest.raises(ConfigError, match=r"plant\.delay\.sensing_delay = 100000000: .*not shorter than the run"):
        load_experiment(PAPER, ["sim.T=0.3", "plant.delay.sensing_delay=100000000"])
    exp = load_experiment(PAPER, ["sim.T=0.3", "plant.delay.sensing_delay=299"])  # one period short of the run
    assert exp.plant_parts is not None


def test_the_cli_refuses_a_delay_longer_than_the_run_with_exit_2(tmp_path, capsys):
    args = ["run", str(PAPER), "--out", str(tmp_path / "r"), "--set", "sim.T=0.3"]
    assert main([*args, "--set", "plant.delay.sensing_delay=100000000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plant.delay.sensing_delay" in err[0] and "never see a measurement" in err[0]
    assert not (tmp_path / "r").exists()


def test_a_push_after_the_run_is_a_warning(capsys):
    push = 'plant.push={"force": [20, 0, 0], "t_on": 3.0, "duration": 0.1}'
    assert main(["check", str(PAPER), "--set", "sim.T=2.5", "--set", push]) == 0
    out = capsys.readouterr().out
    assert "plant.push.t_on = 3 s is not before the run's end (sim.T = 2.5 s): the push never acts" in out


# --------------------------------------------------------------------------- item 3: the waiting line


@pytest.mark.parametrize("tty", [True, False])
def test_the_waiting_line_gives_way_to_the_playing_one(monkeypatch, tty):
    import io
    from types import SimpleNamespace

    from nrftc.playback import live

    answers = iter([0, 0, 0, 2])
    window = SimpleNamespace(web_url="http://127.0.0.1:7000/static/", clients=lambda: next(answers))
    out = io.StringIO()
    out.isatty = lambda: tty  # type: ignore[method-assign]
    monkeypatch.setattr("sys.stdout", out)
    monkeypatch.setattr(live.time, "sleep", lambda s: None)
    live._wait_for_browser(SimpleNamespace(window=window), 10.0, loop=True)
    text = out.getvalue()
    waiting = "waiting for a browser at http://127.0.0.1:7000/static/ ..."
    playing = "browser connected: playing at http://127.0.0.1:7000/static/; Ctrl-C stops\n"
    if tty:  # the terminal's line is replaced: carriage return, erase line
        assert text == waiting + live.CLEAR_LINE + playing
    else:  # a pipe or a log: one line after the other
        assert text == waiting + "\n" + playing


# --------------------------------------------------------------------------- item 9: small but real


def test_check_help_explains_config_and_set(capsys):
    with pytest.raises(SystemExit):
        main(["check", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "config experiment YAML (e.g. configs/paper_table2.yaml)" in text
    assert "--set KEY=VALUE override a config value (repeatable)" in text


def test_a_missing_index_gives_the_valid_range(capsys):
    assert main(["check", str(PAPER), "--set", "controllers[5].params.k1=3"]) == 2
    err = capsys.readouterr().err
    assert "index [5] does not exist: controllers has 3 entries, valid indexes 0 to 2" in err


def test_check_gives_the_initial_error_with_its_unit(capsys):
    assert main(["check", str(PAPER)]) == 0
    assert re.search(r"initial task error \|e\(0\)\| = [0-9.e-]+ m\b", capsys.readouterr().out)


def test_a_single_task_axis_is_a_one_axis_list():
    from nrftc.cli import _task_arg

    assert _task_arg("y") == ["y"] and _task_arg("x, y,rz") == ["x", "y", "rz"]
    assert _task_arg("xy") == "xy" and _task_arg("pose") == "pose" and _task_arg(None) is None


def test_cli_runs_a_default_experiment_on_one_task_axis(tmp_path, capsys):
    urdf = ROOT / "urdf" / "two_link_planar.urdf"
    args = ["run", "--urdf", str(urdf), "--ee-frame", "ee", "--task", "y", "--set", "sim.T=0.3"]
    assert main([*args, "--out", str(tmp_path / "r"), "--no-html", "--no-figures"]) == 0
    out = capsys.readouterr().out
    assert "RMS y=" in out and "--set: sim.T = 0.3 s (the notes above describe the default: sim.T = 10 s)" in out
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["NRFTC"]["axes"] == ["y"]


def test_the_refusal_of_an_incomplete_run_names_incomplete(tmp_path, capsys):
    from nrftc.core.exceptions import IncompleteRunError
    from nrftc.playback import load_run_logs

    res = run_experiment(PAPER, tmp_path / "r", overrides=["sim.T=0.2"], html=False, figures=False)
    man = json.loads((res.run_dir / "run.json").read_text())
    man["status"] = "interrupted"
    (res.run_dir / "run.json").write_text(json.dumps(man))
    with pytest.raises(IncompleteRunError) as info:
        load_run_logs(res.run_dir)
    assert "incomplete=True" in str(info.value) and "--incomplete" not in str(info.value)
    assert main(["view", str(res.run_dir), "--html", str(tmp_path / "p.html")]) == 2
    assert "`--incomplete` shows the finished controllers" in capsys.readouterr().err


# --------------------------------------------------------------------------- item 10: self-contained


def test_the_readme_names_nothing_outside_the_repository():
    readme = (ROOT / "README.md").read_text()
    assert "../" not in readme and "shared/perf-floor" not in readme
    for target in re.findall(r"\]\(([^)#]+)\)", readme):  # every relative link resolves inside the repository
        if not target.startswith("http"):
            assert (ROOT / target).resolve().is_relative_to(ROOT) and (ROOT / target).exists(), target


def test_the_control_benchmark_runs_without_the_perf_floor():
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "tools/bench_control.py", "--steps", "300", "--rounds", "1", "--arms", "two_link", "--floor",
         "none"],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("note: no perf floor folder") and "its columns are skipped" in lines[0]
    assert lines[1].split() == ["arm", "nv", "task", "nrftc", "tight", "ratio", "same", "tau", "(rel)"]
    r = subprocess.run(
        [sys.executable, "tools/bench_control.py", "--floor", str(ROOT / "nowhere")], cwd=ROOT, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 1 and "no perf floor there" in r.stderr


def test_the_cxx_floor_columns_are_skipped_with_one_line_without_its_folder(tmp_path):
    """tools/_benchlib.CxxFloor: no perf floor folder says nothing more; a floor without cxx/ one note."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("_benchlib_t", ROOT / "tools" / "_benchlib.py")
    assert spec is not None and spec.loader is not None
    bl = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bl)
    assert bl.CxxFloor.find(None) == (None, None)
    cxx, note = bl.CxxFloor.find(tmp_path)
    assert cxx is None and note.startswith("note: no C++ floor") and "\n" not in note


def test_a_task_mixing_m_and_rad_has_a_unit_column(tmp_path):
    res = run_experiment(
        ROOT / "configs" / "ur5_circle_pose.yaml", tmp_path / "r", overrides=["sim.T=0.05"], html=False, figures=False
    )
    report = (res.run_dir / "report.md").read_text()
    assert "| controller | axis | unit | RMS [unit] |" in report
    assert re.search(r"\| NRFTC \| rz \| rad \| [0-9.e-]+ \|", report)
    assert re.search(r"\| NRFTC \| x \| m \| [0-9.e-]+ \|", report)
    assert "TV(Fx) per s [N/s or N m/s]" in report


# --------------------------------------------------------------------------- item 5: the FTSMC manifest


def test_the_ftsmc_config_exits_1_and_its_manifest_says_partial(tmp_path, capsys):
    out = tmp_path / "r"
    code = main(["run", str(ROOT / "configs" / "paper_ftsmc.yaml"), "--out", str(out), "--set", "sim.T=0.3"])
    assert code == 1
    man = read_manifest(out)
    assert man["status"] == "partial" and man["controllers"] == {"FTSMC": "singular", "NRFTC": "ok"}
    assert "FTSMC: stopped at t = 0.0000 s" in man["message"]
    assert all((out / f).exists() for f in man["files"])  # every file it lists was written
    assert "nrftc: run failed: FTSMC" in capsys.readouterr().err
    assert main(["view", str(out), "--html", str(tmp_path / "p.html")]) == 0  # readers accept a partial run
    assert "FTSMC: its run stopped before its second sample: nothing to show" in capsys.readouterr().out


# --------------------------------------------------------------------------- item 11: a signal Python drops


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_stop_signal_dropped_inside_a_del_is_raised_again_by_the_view(monkeypatch):
    """SIGTERM's handler raises where the main thread is; inside a ``__del__`` Python prints "Exception ignored"
    and carries on. The view's waiting loop raises the recorded signal again (without that it waited on)."""
    import os
    import signal
    from types import SimpleNamespace

    from nrftc.cli import _stop_signals
    from nrftc.core import exceptions
    from nrftc.core.exceptions import PlaybackError, Terminated
    from nrftc.playback import live

    dropped = []

    class Dies:
        def __del__(self):
            if dropped:  # one signal per half: a second would meet SIG_DFL (the handler's "stop at once")
                return
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(10_000):  # the handler runs here, inside __del__
                    pass
            except Terminated:
                dropped.append(True)
                raise  # what Python then does with it: "Exception ignored in ... __del__"

    window = SimpleNamespace(web_url="http://127.0.0.1:7000/static/", clients=lambda: 0)
    monkeypatch.setattr(live.time, "sleep", lambda s: Dies())  # an object dies while the loop waits
    with pytest.raises(Terminated) as info, _stop_signals():
        live._wait_for_browser(SimpleNamespace(window=window), 5.0)
    assert dropped and info.value.name == "SIGTERM"
    # without the recorded signal the loop would have gone on waiting for a browser
    monkeypatch.setattr(live, "check_stop", lambda: None)
    dropped.clear()
    with pytest.raises(PlaybackError, match="no browser opened"), _stop_signals():
        live._wait_for_browser(SimpleNamespace(window=window), 0.3)
    assert dropped
    assert not exceptions._STOP  # the command's end forgets it
