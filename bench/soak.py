"""Soak test of the playground: several clients hammering one server for minutes.

Starts :class:`wbmc.app.playground.Playground` (Rerun ``embedded`` on free ports unless
``--no-rerun``), opens ``--browsers`` real pages in headless Chromium (the binary and flags of
``wbmc.app.testing.browser``) for the whole run, then lets ``--clients`` client threads (each
with its own RNG) act several times a second for ``--minutes``:

- slider, checkbox, dropdown and vector changes on the attractor controls (most actions);
- hand-target drags: the transform-controls messages a browser sends (drag start, updates,
  drag end), delivered to viser's handler on its event loop as ``tests/test_playground.py``
  does, and releases (the "Release ... hand" buttons);
- pushes (force / duration sliders, then a direction button), pause / step / resume;
- a scene switch (the scene dropdown) or a reset (the button) every 10-20 s per client, and a
  reset whenever the robot fell (falls are expected under random pushes);
- deliberately bad values (NaN, inf, out of range, unknown options) that must be refused.

GUI changes go through the shared server-side handles (``handle.value = ...`` runs the same
callbacks as a browser's change, in the client's thread); with a browser connected, a fraction
(``--msg-fraction``) goes through viser's ``GuiUpdateMessage`` handler as that browser's client
instead (callbacks in viser's thread pool, as for a real browser). Pushes hold a lock around
"set force, set duration, click" so that a refusal is attributed to the client that caused it.

Instrumentation (observation only, nothing of the app is changed): a root logging handler
counts records >= ERROR (the loop's step failures, the render thread's ``log.exception``), the
app's refusal notices (``wbmc.app.playground`` INFO records "... refused") and warnings; stderr is
teed to count printed tracebacks (viser prints exceptions of its thread-pool callbacks);
``threading.excepthook`` records crashed threads; ``Playground.set_attractor`` is wrapped on the
instance to detect GUI changes whose callback never reached it (``_syncing`` set by another
thread) and callbacks fired by the app's own GUI writes (``_syncing`` cleared by another thread).

Every 5 s: sim time, real-time factor, tick / step medians, RSS of this process, of the Rerun
server and of the browser processes, CPU use, exceptions and refusals so far. The real-time
factor ``rtf`` is measured here from the loop's step counter (sim seconds stepped per wall
second) over the 5 s, counting only while the robot runs (not paused, not fallen): resets and
scene switches every few seconds make the loop's own 2 s window (``rtf_loop``) restart often.

    python bench/soak.py [--minutes 10] [--clients 3] [--browsers 1] [--no-rerun] [--json]

One job per module of ``bench/soak_parts/``: ``settings`` (periods, action weights, the bad
values), ``counters`` (samples, counters), ``instrument`` (log / stderr / thread-crash
counting), ``processes`` (memory and CPU of the processes), ``monitor`` (falls, resets, the
running RTF), ``clients`` (the simulated users), ``browsers`` (the Chromium pages), ``checks``
(GUI against simulation at the end), ``run`` (the soak) and ``report`` (figures, table,
tracebacks); this file is the command line.

``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from soak_parts.report import report
from soak_parts.run import run
from soak_parts.settings import ACTIONS, BAD_KINDS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--clients", type=int, default=3)
    parser.add_argument("--browsers", type=int, default=1, help="Chromium pages (0: none)")
    parser.add_argument("--no-rerun", action="store_true", help="rerun='off'")
    parser.add_argument("--scene", default="stand")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--msg-fraction",
        type=float,
        default=0.3,
        help="share of GUI changes sent as a connected browser's GuiUpdateMessage",
    )
    parser.add_argument(
        "--skip-bad",
        type=lambda s: [k for k in s.split(",") if k],
        default=[],
        help=f"comma-separated bad-value kinds not to send, of: {', '.join(BAD_KINDS)}",
    )
    parser.add_argument(
        "--action-weights",
        type=lambda s: [(k, float(v)) for k, v in (kv.split("=") for kv in s.split(",") if kv)],
        default=[],
        help=f"override action weights, e.g. push=0,bad=2 (of: {', '.join(ACTIONS)})",
    )
    parser.add_argument("--samples-json", type=Path, help="also write every 5 s sample here")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    unknown = set(args.skip_bad) - set(BAD_KINDS)
    if unknown:
        parser.error(f"unknown bad-value kinds: {sorted(unknown)}")
    unknown = {k for k, _ in args.action_weights} - set(ACTIONS)
    if unknown:
        parser.error(f"unknown actions: {sorted(unknown)}")

    fig = run(args)
    report(fig)
    rows = fig.pop("_samples_table")
    if args.samples_json is not None:
        args.samples_json.write_text(json.dumps(rows))
    if args.json:
        print(json.dumps(fig, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
