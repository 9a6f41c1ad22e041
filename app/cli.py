"""``wbmc``: the project's command line (subcommands import their dependencies lazily).

Exit codes: 0 done; 1 the robot fell or the simulation diverged (metrics written); 2 bad
input (the message names the field or flag); 3 an internal error (a bug: one line here, the
traceback in ``wbmc-error.log`` of the output folder or the working directory). Never a
traceback on the terminal.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from wbmc.app.interrupted import interrupt_on_signals, report  # small: signal, sys, threading
from wbmc.app.output import output_dir  # small: os, pathlib
from wbmc.app.playground_args import add_playground_parser  # small: argparse only


def _cmd_check_model(args: argparse.Namespace) -> int:
    from wbmc.app.check_model import main_check_model

    try:
        return main_check_model(args.file, args.json, args.servos_as_motors)
    except MemoryError:
        print(
            f"wbmc check-model: error: {args.file}: the model needs more memory than this "
            "machine has",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: one line, the traceback in wbmc-error.log
        return _internal_error("check-model", exc, None)


def _cmd_init(args: argparse.Namespace) -> int:
    from wbmc.app.init_robot import main_init

    try:
        return main_init(args.model, args.out, args.json, args.tune, args.servos_as_motors)
    except Exception as exc:  # a bug: one line, the traceback in wbmc-error.log
        return _internal_error("init", exc, None)


def _cmd_info(args: argparse.Namespace) -> int:
    from wbmc.fast_step import loop_step_status, tick_status
    from wbmc.model import load_robot

    robot = load_robot()  # the default model
    print(f"controller tick: {tick_status()}\nloop step: {loop_step_status()}")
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
MAX_CLASSROOM = 64  # robots at most in a classroom (each a simulation thread, ~40 MB)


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


def _headless(command: str, args: argparse.Namespace, run: Callable[[Path], dict]) -> Any:
    """``run(out)`` for a headless command (``wbmc run``, ``wbmc compare``): ``(out, its
    result)``, or the exit code of bad input (2, one line), an interrupt (128 + the signal,
    one line: :func:`wbmc.app.interrupted.report`) or a bug (3)."""
    from wbmc.scene import SceneError

    try:
        out = output_dir(args.out)
    except ValueError as exc:
        print(f"wbmc {command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return out, run(out)
    except (SceneError, FileNotFoundError, ValueError) as exc:
        print(f"wbmc {command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:  # Ctrl-C, or a signal under interrupt_on_signals
        return report(command, exc, out)
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error(command, exc, out if out.is_dir() else None)


def _cmd_run(args: argparse.Namespace) -> int:
    def run(out: Path) -> dict:
        from wbmc.app.headless import run_scene

        return run_scene(
            args.scene, out, duration=args.duration, progress=not args.quiet,
            rate_hz=args.log_rate, servos_as_motors=args.servos_as_motors,
        )  # fmt: skip

    done = _headless("run", args, run)
    if isinstance(done, int):
        return done
    out, metrics = done
    status = "FELL" if metrics["fell"] else ("DIVERGED" if metrics["diverged"] else "ok")
    effort = (
        "no tick ran: " + str(metrics["status"])
        if metrics["effort_start"] is None
        else f"effort {metrics['effort_start']:.1f} -> {metrics['effort_end']:.1f}"
    )
    print(
        f"{metrics['scene']}: {status}, {metrics['sim_time_s']:.2f} s simulated in "
        f"{metrics['wall_time_s']:.2f} s; {effort}"
    )
    for name in ("recording.rrd", "metrics.json", "figure.png"):
        print(f"  wrote {out / name}")
    if metrics.get("rerun_rows_dropped"):
        print(f"  warning: {metrics['rerun_rows_dropped']} recording rows dropped (slow disk)")
    return EXIT_FELL if (metrics["fell"] or metrics["diverged"]) else EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    def run(out: Path) -> dict:
        from wbmc.app.compare import run_compare

        return run_compare(
            args.scene, out, sets=args.set, t_from=args.t_from, duration=args.duration,
            progress=not args.quiet, rate_hz=args.log_rate,
        )  # fmt: skip

    with interrupt_on_signals():  # SIGTERM and SIGHUP too: the merge's child, the part files
        done = _headless("compare", args, run)
    if isinstance(done, int):
        return done
    out, result = done
    first = result["first_difference_s"]
    print(
        f"{result['scene']}: B differs from A "
        + ("never" if first is None else f"from {first:.3f} s")
        + f" (max |q_A - q_B| {result['max_abs_q_diff_rad']:.4g} rad)"
    )
    failed = False
    for key in ("a", "b"):
        m = result[key]
        status = "FELL" if m["fell"] else ("DIVERGED" if m["diverged"] else "ok")
        failed = failed or status != "ok"
        print(
            f"  {key.upper()}: {status}, {m['sim_time_s']:.2f} s; effort "
            f"{m['effort_start']:.1f} -> {m['effort_end']:.1f}"
        )
    for name in ("compare.json", "compare.png", "recording.rrd"):
        print(f"  wrote {out / name}")
    return EXIT_FELL if failed else EXIT_OK


def _cmd_playground(args: argparse.Namespace) -> int:
    from wbmc.app.headless import check_log_rate
    from wbmc.app.playground import PlaygroundConfig, main_playground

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
        for folder in args.model_dir:
            if not Path(folder).is_dir():
                raise ValueError(f"--model-dir {folder}: not a directory")
        if not 0 <= args.classroom <= MAX_CLASSROOM:
            raise ValueError(
                f"--classroom: must be a number of robots in [1, {MAX_CLASSROOM}] (0: one robot "
                f"for every browser), got {args.classroom}"
            )
        if not (math.isfinite(args.classroom_grace) and 0.0 <= args.classroom_grace <= 3600.0):
            raise ValueError(
                f"--classroom-grace: must be seconds in [0, 3600], got {args.classroom_grace}"
            )
        model = args.model
        if args.robot is not None:
            from wbmc.app.menagerie import robot_scene

            model = robot_scene(args.robot)
    except ValueError as exc:
        print(f"wbmc playground: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # Ctrl-C during a robot's download
        print("wbmc playground: interrupted", file=sys.stderr)
        return 130
    cfg = PlaygroundConfig(
        host=args.host,
        port=args.port,
        scene=args.scene or "stand",
        model=Path(model) if model is not None else None,
        servos_as_motors=args.servos_as_motors,
        rerun=args.rerun,
        rerun_url=args.rerun_url,
        rerun_grpc_port=args.rerun_grpc_port,
        rerun_web_port=args.rerun_web_port,
        save_rrd=Path(args.save_rrd) if args.save_rrd else None,
        log_rate_hz=args.log_rate,
        rerun_memory_limit=args.rerun_memory_limit,
        allowed_origins=tuple(args.allow_origin),
        token=args.token,
        view_token=args.view_token,
        rerun_host=args.rerun_host,
        model_dirs=tuple(Path(folder) for folder in args.model_dir),
        classroom=args.classroom,
        classroom_grace_s=args.classroom_grace,
    )
    try:
        return main_playground(cfg)
    except (SceneError, FileNotFoundError, OSError, ValueError) as exc:
        print(f"wbmc playground: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("playground", exc, None)


def _cmd_tune(args: argparse.Namespace) -> int:
    from wbmc.app.tune.runner import HOW_TO_INSTALL, ray_available
    from wbmc.app.tune.spec import MAX_TRIALS, SpecError, load_spec

    try:
        out = output_dir(args.out)
        if args.trials is not None and not 1 <= args.trials <= MAX_TRIALS:
            raise ValueError(f"--trials: must be in [1, {MAX_TRIALS}], got {args.trials}")
        spec = load_spec(args.spec)  # every check before any trial starts
    except (ValueError, SpecError) as exc:
        print(f"wbmc tune: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not ray_available():
        print(f"wbmc tune: Ray Tune is not installed: {HOW_TO_INSTALL}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.trials is not None:
        from dataclasses import replace

        spec = replace(spec, trials=args.trials)
    from wbmc.app.tune.interrupt import Interrupts

    interrupts = Interrupts()
    interrupts.install()  # before Ray starts: a signal from here on stops the study cleanly
    try:
        return _tune(args, spec, out, interrupts)
    finally:
        interrupts.restore()


def _tune(args: argparse.Namespace, spec, out: Path, interrupts) -> int:  # noqa: ANN001
    """``wbmc tune`` once the input is checked: Ray joined, the scene's own setting scored, the
    study, the files; an interrupt (:mod:`wbmc.app.tune.interrupt`) writes the trials that ran."""
    import signal
    import time

    from wbmc.app.tune.report import Interruption, write_report
    from wbmc.app.tune.runner import AddressError, Study, ray_session
    from wbmc.app.tune.trial import run_trial

    t0 = time.perf_counter()
    rows: list = []
    default: dict = {"objective": float("nan"), "error": "interrupted before it was scored"}
    default.update({s: None for s in spec.scores})
    planned = Study.trials_planned(spec)
    study = None
    try:
        try:
            with ray_session(args.address, interrupts):
                try:  # the scene's own setting, scored in the same run
                    default = run_trial(spec, {})
                except Exception as exc:  # recorded, not fatal (as a failed trial)
                    default = {"objective": float("nan"), "error": f"{type(exc).__name__}: {exc}"}
                    default.update({s: None for s in spec.scores})
                study = Study(spec, out, interrupts, progress=not args.quiet)
                rows = study.run()
        except KeyboardInterrupt:  # a signal outside the search, or a second one
            interrupts.note(interrupts.signum or signal.SIGINT)
            rows = study.rows_so_far() if study is not None else []
        stopped = None
        if interrupts.interrupted:
            stopped = Interruption(interrupts.signal_name, len(rows), planned)
        summary = write_report(
            out, spec, rows, default, time.perf_counter() - t0, args.address, stopped
        )
    except AddressError as exc:
        print(f"wbmc tune: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:  # a signal while the files were written: they may be partial
        print(f"wbmc tune: interrupted ({interrupts.signal_name})", file=sys.stderr)
        return interrupts.exit_code
    except Exception as exc:  # a bug: no traceback on the terminal, exit 3
        return _internal_error("tune", exc, out if out.is_dir() else None)
    best = summary["best_objective"]
    wrote = f"wrote {out}/results.csv, summary.json"
    if stopped is not None:
        print(
            f"wbmc tune: interrupted ({stopped.signal}) after {stopped.ran} of "
            f"{stopped.planned} trials; {wrote}" + (", best_so_far.toml" if best is not None
                                                    else ""),
            file=sys.stderr,
        )  # fmt: skip
        return interrupts.exit_code
    print(
        f"{spec.name}: {summary['trials']} trials ({summary['failed_trials']} failed) in "
        f"{summary['wall_time_s']:.0f} s; best objective "
        f"{'none' if best is None else f'{best:.5g}'} (the scene's own: "
        f"{summary['default_objective']}); {wrote}" + (", best.toml" if best is not None else "")
    )
    return EXIT_OK


def _cmd_figure(args: argparse.Namespace) -> int:
    try:
        out = output_dir(args.out)
    except ValueError as exc:
        print(f"wbmc figure: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        from wbmc.app.fig4 import write_fig4

        write_fig4(out)
    except ValueError as exc:  # --out cannot be created
        print(f"wbmc figure: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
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

    check = sub.add_parser(
        "check-model",
        help="check an MJCF robot before running it: joints, motors (gear, torque limit), "
        "mass, candidate feet, pinocchio against MuJoCo",
    )
    check.add_argument("file", help="an MJCF file")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.add_argument(
        "--servos-as-motors",
        action="store_true",
        help="drive joints the model gives position or velocity actuators as torque motors "
        "within their forcerange (else such a model is refused)",
    )
    check.set_defaults(func=_cmd_check_model)

    init = sub.add_parser(
        "init",
        help="bring a robot in from its MJCF alone: supports, posture, hands, scaled "
        "parameters; write the scene, then check it stands, its push limits and a reach",
    )
    init.add_argument("model", help="an MJCF file (e.g. a publisher's scene.xml)")
    init.add_argument(
        "--out", default=None, help="the scene file to write (default: <model>_wbmc.toml here)"
    )
    init.add_argument("--json", action="store_true", help="print one JSON object")
    init.add_argument(
        "--tune", action="store_true", help="then improve the weights with wbmc tune (Ray)"
    )
    init.add_argument(
        "--servos-as-motors",
        action="store_true",
        help="drive the model's position or velocity actuators as torque motors within their "
        "forcerange (the scene says servos_as_motors = true)",
    )
    init.set_defaults(func=_cmd_init)

    run = sub.add_parser(
        "run", help="run a scene headless: recording, metrics and figure", parents=[tick]
    )
    run.add_argument("scene", help="a scene file, or a name in scenes/ (e.g. bent_knees)")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--duration", type=float, default=None, help="[s] override the scene's")
    run.add_argument("--log-rate", type=float, default=100.0, help="Rerun logging rate [Hz]")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.add_argument(
        "--servos-as-motors",
        action="store_true",
        help="as the scene key servos_as_motors = true: position or velocity actuators driven "
        "as torque motors within their forcerange",
    )
    run.set_defaults(func=_cmd_run)

    cmp_ = sub.add_parser(
        "compare",
        help="what-if, headless: the scene as written (A) against it with overrides from a "
        "time on (B); compare.json, compare.png, one recording.rrd of both",
        parents=[tick],
    )
    cmp_.add_argument("scene", help="a scene file, or a name in scenes/ (e.g. push_recovery)")
    cmp_.add_argument("--out", required=True, help="output directory")
    cmp_.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME.FIELD=VALUE",
        help="an override of run B: an attractor of the scene, one of its fields, a TOML value "
        "(mom_j.weight=0, mom_j.enabled=false, ee_r_wrist.target=[0.3,-0.2,0.9]); repeatable",
    )
    cmp_.add_argument(
        "--from",
        dest="t_from",
        type=float,
        default=0.0,
        metavar="T",
        help="[s] B takes the overrides at this sim time, A's trajectory until then (default 0)",
    )
    cmp_.add_argument("--duration", type=float, default=None, help="[s] override the scene's")
    cmp_.add_argument("--log-rate", type=float, default=100.0, help="Rerun logging rate [Hz]")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")
    cmp_.set_defaults(func=_cmd_compare)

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

    pg = add_playground_parser(sub, tick, MAX_CLASSROOM)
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
