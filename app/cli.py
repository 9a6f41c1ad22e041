"""``wbmc``: the project's command line (subcommands import their dependencies lazily).

Exit codes: 0 done; 1 the robot fell or the simulation diverged (metrics written); 2 bad
input (the message names the field or flag); 3 an internal error (a bug: one line here, the
traceback in ``wbmc-error.log`` of the output folder or the working directory). Never a
traceback on the terminal.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_info(args: argparse.Namespace) -> int:
    from wbmc.compiled import tick_status
    from wbmc.model import load_robot

    robot = load_robot()  # the default model
    print(f"controller tick: {tick_status()}")
    print(f"{robot.name.upper()} model: {robot.xml_path}")
    print(f"  nq {robot.pin.nq}, nv {robot.nv}, actuated joints {robot.n}")
    print(f"  total mass {robot.total_mass:.3f} kg")
    keys = [robot.mj.key(i).name for i in range(robot.mj.nkey)]
    print(f"  keyframes: {', '.join(keys)}")
    print(f"  feet: {', '.join(robot.feet) or 'none'}; hands: {', '.join(robot.hands) or 'none'}")
    print(f"  studied joints: {', '.join(robot.studied_joints)}; pushed at: {robot.push_body}")
    for name, lo, hi in zip(robot.joint_names, robot.q_lower, robot.q_upper, strict=True):
        print(f"  {name:9s} [{lo:+.4f}, {hi:+.4f}] rad")
    return 0


EXIT_OK, EXIT_FELL, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3


def _internal_error(cmd: str, exc: BaseException, folder: Path | None) -> int:
    """Report a bug in one line; the traceback goes to a file, not the terminal."""
    import traceback

    text = "".join(traceback.format_exception(exc))
    where = "not written"
    for base in (folder, Path.cwd()):
        if base is None:
            continue
        try:
            path = base / "wbmc-error.log"
            path.write_text(text)
            where = str(path)
            break
        except OSError:
            continue
    print(
        f"wbmc {cmd}: internal error: {type(exc).__name__}: {exc} (traceback: {where}); "
        "please report it",
        file=sys.stderr,
    )
    return EXIT_INTERNAL


def _cmd_run(args: argparse.Namespace) -> int:
    from wbmc.scene import SceneError

    out = Path(args.out)
    try:
        from app.headless import run_scene

        metrics = run_scene(
            args.scene,
            out,
            duration=args.duration,
            progress=not args.quiet,
            rate_hz=args.log_rate,
        )
    except (SceneError, FileNotFoundError, ValueError) as exc:
        print(f"wbmc run: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("wbmc run: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("run", exc, out if out.is_dir() else None)
    status = "FELL" if metrics["fell"] else ("DIVERGED" if metrics["diverged"] else "ok")
    print(
        f"{metrics['scene']}: {status}, {metrics['sim_time_s']:.2f} s simulated in "
        f"{metrics['wall_time_s']:.2f} s; effort {metrics['effort_start']:.1f} -> "
        f"{metrics['effort_end']:.1f}"
    )
    for name in ("recording.rrd", "metrics.json", "figure.png"):
        print(f"  wrote {out / name}")
    if metrics.get("rerun_rows_dropped"):
        print(f"  warning: {metrics['rerun_rows_dropped']} recording rows dropped (slow disk)")
    return EXIT_FELL if (metrics["fell"] or metrics["diverged"]) else EXIT_OK


def _cmd_playground(args: argparse.Namespace) -> int:
    from app.headless import check_log_rate
    from app.playground import PlaygroundConfig, main_playground
    from wbmc.scene import SceneError

    try:
        check_log_rate(args.log_rate)
        for flag, port in (
            ("--port", args.port),
            ("--rerun-grpc-port", args.rerun_grpc_port),
            ("--rerun-web-port", args.rerun_web_port),
        ):
            if not 1 <= port <= 65535:
                raise ValueError(f"{flag}: must be a port number in [1, 65535], got {port}")
    except ValueError as exc:
        print(f"wbmc playground: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    cfg = PlaygroundConfig(
        host=args.host,
        port=args.port,
        scene=args.scene,
        rerun=args.rerun,
        rerun_url=args.rerun_url,
        rerun_grpc_port=args.rerun_grpc_port,
        rerun_web_port=args.rerun_web_port,
        save_rrd=Path(args.save_rrd) if args.save_rrd else None,
        log_rate_hz=args.log_rate,
        rerun_memory_limit=args.rerun_memory_limit,
        allowed_origins=tuple(args.allow_origin),
    )
    try:
        return main_playground(cfg)
    except (SceneError, FileNotFoundError, OSError, ValueError) as exc:
        print(f"wbmc playground: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("playground", exc, None)


def _cmd_tune(args: argparse.Namespace) -> int:
    import time

    from app.tune.runner import HOW_TO_INSTALL, ray_available
    from app.tune.spec import SpecError, load_spec

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"wbmc tune: error: --out {out} is a file, not a directory", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.trials is not None and not 1 <= args.trials <= 10_000:
        print(
            f"wbmc tune: error: --trials must be in [1, 10000], got {args.trials}", file=sys.stderr
        )
        return EXIT_BAD_INPUT
    try:
        spec = load_spec(args.spec)  # every check before any trial starts
    except SpecError as exc:
        print(f"wbmc tune: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not ray_available():
        print(f"wbmc tune: Ray Tune is not installed: {HOW_TO_INSTALL}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from app.tune.report import write_report
        from app.tune.runner import run_search
        from app.tune.trial import run_trial

        if args.trials is not None:
            from dataclasses import replace

            spec = replace(spec, trials=args.trials)
        t0 = time.perf_counter()
        try:  # the scene's own setting, scored in the same run
            default = run_trial(spec, {})
        except Exception as exc:  # recorded, not fatal (as a failed trial)
            default = {"objective": float("nan"), "error": f"{type(exc).__name__}: {exc}"}
            default.update({s: None for s in spec.scores})
        rows = run_search(spec, out, address=args.address, progress=not args.quiet)
        summary = write_report(out, spec, rows, default, time.perf_counter() - t0, args.address)
    except KeyboardInterrupt:
        print("wbmc tune: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("tune", exc, out if out.is_dir() else None)
    best = summary["best_objective"]
    print(
        f"{spec.name}: {summary['trials']} trials ({summary['failed_trials']} failed) in "
        f"{summary['wall_time_s']:.0f} s; best objective "
        f"{'none' if best is None else f'{best:.5g}'} (the scene's own: "
        f"{summary['default_objective']}); wrote {out}/results.csv, summary.json"
        + (", best.toml" if best is not None else "")
    )
    return EXIT_OK


def _cmd_figure(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"wbmc figure: error: --out {out} is a file, not a directory", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from app.fig4 import write_fig4

        write_fig4(out)
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("figure", exc, out if out.is_dir() else None)
    print(f"wrote {out / 'fig4.png'} and {out / 'fig4.json'}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbmc",
        description="Attractor-based whole-body motion control (WBMC) of the COMAN humanoid.",
    )
    tick = argparse.ArgumentParser(add_help=False)
    tick.add_argument(
        "--tick",
        choices=("auto", "compiled", "python"),
        default="auto",
        help="the controller tick: auto (the compiled C++ tick when installed, default), "
        "compiled (an error if it is not), python (the reference implementation)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="print the COMAN model's facts", parents=[tick])
    info.set_defaults(func=_cmd_info)

    run = sub.add_parser(
        "run", help="run a scene headless: recording, metrics and figure", parents=[tick]
    )
    run.add_argument("scene", help="a scene file, or a name in scenes/ (e.g. bent_knees)")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--duration", type=float, default=None, help="[s] override the scene's")
    run.add_argument("--log-rate", type=float, default=100.0, help="Rerun logging rate [Hz]")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    tune = sub.add_parser(
        "tune", help="tune the attractors' weights on Ray Tune (a spec: tune/quick.toml)"
    )
    tune.add_argument("spec", help="a tuning spec (TOML), e.g. tune/quick.toml")
    tune.add_argument("--out", required=True, help="output directory")
    tune.add_argument("--trials", type=int, default=None, help="override the spec's trials")
    tune.add_argument(
        "--address", default=None, help="join a running Ray cluster (default: a local Ray)"
    )
    tune.add_argument("--quiet", action="store_true", help="no progress bar")
    tune.set_defaults(func=_cmd_tune)

    figure = sub.add_parser("figure", help="draw one of the paper's figures (fig4)")
    figure.add_argument("which", choices=("fig4",), help="fig4: MinEff on the 1-link robot")
    figure.add_argument("--out", required=True, help="output directory")
    figure.set_defaults(func=_cmd_figure)

    pg = sub.add_parser(
        "playground", help="start the browser playground (viser + Rerun)", parents=[tick]
    )
    pg.add_argument("--host", default="127.0.0.1", help="bind address (default loopback only)")
    pg.add_argument("--port", type=int, default=8080, help="viser port")
    pg.add_argument("--scene", default="stand", help="start scene (name in scenes/ or a file)")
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
    pg.set_defaults(func=_cmd_playground)
    return parser


def _choose_tick(tick: str) -> str | None:
    """Apply ``--tick`` (through WBMC_TICK, so every simulation of the process follows it);
    returns an error message when the choice cannot run."""
    import os

    from wbmc.compiled import TICK_ENV, tick_choice

    if tick != "auto":
        os.environ[TICK_ENV] = tick
    try:
        tick_choice("auto", "eq3")
    except (RuntimeError, ValueError) as exc:
        return f"--tick {tick}: {exc}"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    problem = _choose_tick(getattr(args, "tick", "auto"))
    if problem:
        print(f"wbmc: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except BrokenPipeError:  # `wbmc info | head`: the reader left; not an error of ours
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
