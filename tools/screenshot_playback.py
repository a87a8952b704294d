#!/usr/bin/env python3
"""Screenshot an nrftc playback.html in headless Chromium, paused at a given time (for the docs).

Usage::

    python tools/screenshot_playback.py runs/x/playback.html docs/img/playback.png --time 2.5

The page is loaded from disk through the DevTools protocol over a pipe (no network port), and
any request it makes besides itself and inline data is reported as a failure.
"""

from __future__ import annotations

import argparse
import sys
from urllib.parse import urlparse

from nrftc.playback import PlaybackError, read_playback_html, screenshot_playback


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("html", help="playback file written by nrftc (export_html / nrftc view --html)")
    parser.add_argument("out", help="PNG to write")
    parser.add_argument("--time", type=float, default=None, help="animation time to show [s] (default: middle)")
    parser.add_argument("--width", type=int, default=1280, help="image width [px]")
    parser.add_argument("--height", type=int, default=720, help="image height [px]")
    parser.add_argument("--browser", default=None, help="browser executable (default: search for Chromium)")
    args = parser.parse_args(argv)
    try:
        meta = read_playback_html(args.html).meta
        t = 0.5 * float(meta.get("duration", 0.0)) if args.time is None else args.time
        shot = screenshot_playback(
            args.html, args.out, time=t, width=args.width, height=args.height, browser=args.browser
        )
    except (OSError, PlaybackError) as err:  # BrowserError is a PlaybackError
        print(f"screenshot_playback: {err}", file=sys.stderr)
        return 1
    remote = [u for u in shot.requests if urlparse(u).scheme not in ("file", "data", "blob", "about")]
    problems = [line for line in shot.console if line.startswith(("exception", "console.error"))]
    for line in problems:
        print(f"screenshot_playback: page: {line}", file=sys.stderr)
    for url in remote:
        print(f"screenshot_playback: page requested {url}", file=sys.stderr)
    print(f"{args.out}: {args.width}x{args.height} at t = {t:g} s")
    return 1 if remote or problems else 0


if __name__ == "__main__":
    sys.exit(main())
