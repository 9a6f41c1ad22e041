"""The ``wbmc playground`` command line (its options; :mod:`wbmc.app.cli` runs it)."""

from __future__ import annotations

import argparse
from typing import Any


def add_playground_parser(sub: Any, tick: argparse.ArgumentParser, max_classroom: int) -> Any:
    """Add the ``playground`` subcommand and its options to ``sub``; return its parser."""
    MAX_CLASSROOM = max_classroom  # noqa: N806 - the name the help texts use
    pg = sub.add_parser(
        "playground", help="start the browser playground (viser + Rerun)", parents=[tick]
    )
    pg.add_argument("--host", default="127.0.0.1", help="bind address (default loopback only)")
    pg.add_argument("--port", type=int, default=8080, help="viser port")
    start = pg.add_mutually_exclusive_group()
    start.add_argument(
        "--scene", default=None, help="start scene (name in scenes/ or a file; default stand)"
    )
    start.add_argument(
        "--model",
        default=None,
        metavar="FILE",
        help="start on this robot (any MJCF file, e.g. a publisher's scene.xml) with the scene "
        "`wbmc init` writes for it; its folder's models are offered too",
    )
    start.add_argument(
        "--robot",
        default=None,
        metavar="NAME",
        help="start on a MuJoCo Menagerie robot (e.g. unitree_g1): downloaded on first use, or "
        "read from MENAGERIE_ROOT/NAME/ when that is set; then as --model",
    )
    pg.add_argument(
        "--servos-as-motors",
        action="store_true",
        help="with --model or --robot: the model's position or velocity actuators driven as "
        "torque motors within their forcerange",
    )
    pg.add_argument(
        "--rerun",
        choices=("embedded", "external", "off"),
        default="embedded",
        help="embedded: serve the Rerun web viewer from the app (default); external: stream to "
        "a running viewer at --rerun-url; off: no Rerun",
    )
    pg.add_argument("--rerun-url", default="rerun+http://127.0.0.1:9876/proxy")
    pg.add_argument("--rerun-grpc-port", type=int, default=9876)
    pg.add_argument("--rerun-web-port", type=int, default=9090)
    pg.add_argument("--save-rrd", default=None, help="also save the session to this .rrd file")
    pg.add_argument("--log-rate", type=float, default=50.0, help="Rerun logging rate [Hz]")
    pg.add_argument(
        "--rerun-memory-limit",
        default="256MiB",
        help="how much the embedded Rerun server buffers for late viewers (oldest dropped)",
    )
    pg.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="ORIGIN",
        help="also accept websocket connections from pages of this origin (e.g. "
        "http://myhost:8080 behind a proxy); repeatable. The page's own origin is always "
        "accepted, every other one refused",
    )
    pg.add_argument(
        "--token",
        default=None,
        help="require this token from every browser (as Jupyter does: open "
        "http://HOST:PORT/?token=T); generated when --host is not loopback",
    )
    pg.add_argument(
        "--view-token",
        default=None,
        help="a second token for a view-only link (everything shown, every change refused); "
        "generated whenever a token is in use",
    )
    pg.add_argument(
        "--rerun-host",
        default="127.0.0.1",
        help="where the embedded Rerun server listens (default loopback only, whatever --host "
        "is; 0.0.0.0 shares it, without a token)",
    )
    pg.add_argument(
        "--model-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="also offer the MJCF models in DIR to scenes uploaded from the browser (the "
        "repository's assets/ always); repeatable",
    )
    pg.add_argument(
        "--classroom",
        type=int,
        default=0,
        metavar="N",
        help="a robot for each browser (its own simulation, board, timeline and pushes), up "
        f"to N (at most {MAX_CLASSROOM}); the next browser sees the first robot, view-only",
    )
    pg.add_argument(
        "--classroom-grace",
        type=float,
        default=60.0,
        metavar="S",
        help="with --classroom: how long a robot whose browser left waits for it, paused (a "
        "reload gets it back) before it is reset and given to another browser [s]",
    )
    return pg
