"""Showing a run directory (``nrftc view RUN_DIR``): live in MeshCat, or as an HTML file."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .export import export_html
from .live import close_viewer, play
from .logs import load_run_logs, select

if TYPE_CHECKING:
    from meshcat import Visualizer


def view_run_dir(
    run_dir: str | os.PathLike,
    robot_loader: Callable[[Path], Any],
    controller: str | Sequence[str] | None = None,
    speed: float = 1.0,
    loop: bool = False,
    html: str | os.PathLike | None = None,
    *,
    side_by_side: bool = False,
    fps: float | None = None,
    viewer: Visualizer | str | None = None,
    wait_for_browser: float = 300.0,
    incomplete: bool = False,
) -> Path | None:
    """Show a run directory's logs (``nrftc view RUN_DIR``): live, or as an HTML file.

    Args:
        run_dir: directory holding ``config.yaml`` and one ``<controller>.npz`` per controller.
        robot_loader: ``robot_loader(run_dir) -> robot`` (e.g. rebuilding it from ``config.yaml``).
        controller: name (or names) of the logs to show; all when None.
        speed: live playback rate.
        loop: repeat live playback until interrupted.
        html: write this HTML file instead of playing live.
        side_by_side: show several controllers at once as offset copies.
        fps: frame rate [1/s] (default 30).
        viewer: live viewer to use (default: start a server on 127.0.0.1).
        wait_for_browser: live only: wait up to this long [s] for a browser to open the printed URL.
        incomplete: show the finished controllers of a run whose manifest is not ``complete``.

    Returns:
        The HTML path when ``html`` is given, else None (after playing).

    Raises:
        IncompleteRunError: the run did not finish (no ``complete`` manifest) and ``incomplete`` is false.
        PlaybackError: no logs, unknown controller, or a server that does not answer.
    """
    run_dir = Path(run_dir)
    logs = load_run_logs(run_dir, incomplete=incomplete)
    if controller is None:  # a controller that stopped before its second sample has nothing to show
        empty = [name for name, lg in logs.items() if np.size(lg.get("t", ())) < 2]
        if empty and len(empty) < len(logs):
            for name in empty:
                print(f"{name}: its run stopped before its second sample: nothing to show", flush=True)
                del logs[name]
    select(logs, controller)  # fail on a bad name before building the robot
    robot = robot_loader(run_dir)
    rate = 30.0 if fps is None else fps
    if html is not None:
        return export_html(robot, logs, html, fps=rate, controller=controller, side_by_side=side_by_side)
    own = viewer is None  # play stops a server it started when it raises (SIGTERM's Terminated included)
    vis = play(
        robot, logs, speed=speed, loop=loop, viewer=viewer, controller=controller, side_by_side=side_by_side,
        fps=rate, wait_for_browser=wait_for_browser if own else 0.0,
    )  # fmt: skip
    if own:
        close_viewer(vis)
    return None
