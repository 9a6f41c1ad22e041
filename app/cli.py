"""``wbmc``: the project's command line (subcommands import their dependencies lazily)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _cmd_info(args: argparse.Namespace) -> int:
    from wbmc.model import load_coman

    coman = load_coman()
    print(f"COMAN model: {coman.xml_path}")
    print(f"  nq {coman.pin.nq}, nv {coman.nv}, actuated joints {coman.n}")
    print(f"  total mass {coman.total_mass:.3f} kg")
    keys = [coman.mj.key(i).name for i in range(coman.mj.nkey)]
    print(f"  keyframes: {', '.join(keys)}")
    for name, lo, hi in zip(coman.joint_names, coman.q_lower, coman.q_upper, strict=True):
        print(f"  {name:9s} [{lo:+.4f}, {hi:+.4f}] rad")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from wbmc.scene import SceneError

    try:
        from app.headless import run_scene

        metrics = run_scene(
            args.scene,
            Path(args.out),
            duration=args.duration,
            progress=not args.quiet,
            rate_hz=args.log_rate,
        )
    except (SceneError, FileNotFoundError, ValueError) as exc:
        print(f"wbmc run: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    status = "FELL" if metrics["fell"] else ("DIVERGED" if metrics["diverged"] else "ok")
    print(
        f"{metrics['scene']}: {status}, {metrics['sim_time_s']:.2f} s simulated in "
        f"{metrics['wall_time_s']:.2f} s; effort {metrics['effort_start']:.1f} -> "
        f"{metrics['effort_end']:.1f}"
    )
    for name in ("recording.rrd", "metrics.json", "figure.png"):
        print(f"  wrote {out / name}")
    return 1 if (metrics["fell"] or metrics["diverged"]) else 0


def _cmd_playground(args: argparse.Namespace) -> int:
    from app.playground import PlaygroundConfig, main_playground
    from wbmc.scene import SceneError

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
    )
    try:
        return main_playground(cfg)
    except (SceneError, FileNotFoundError, OSError, ValueError) as exc:
        print(f"wbmc playground: error: {exc}", file=sys.stderr)
        return 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbmc",
        description="Attractor-based whole-body motion control (WBMC) of the COMAN humanoid.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="print the COMAN model's facts")
    info.set_defaults(func=_cmd_info)

    run = sub.add_parser("run", help="run a scene headless: recording, metrics and figure")
    run.add_argument("scene", help="a scene file, or a name in scenes/ (e.g. bent_knees)")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--duration", type=float, default=None, help="[s] override the scene's")
    run.add_argument("--log-rate", type=float, default=100.0, help="Rerun logging rate [Hz]")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run)

    pg = sub.add_parser("playground", help="start the browser playground (viser + Rerun)")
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
    pg.set_defaults(func=_cmd_playground)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
