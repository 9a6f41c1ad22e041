"""``wbmc``: the project's command line (subcommands import their dependencies lazily)."""

from __future__ import annotations

import argparse
import sys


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wbmc",
        description="Attractor-based whole-body motion control (WBMC) of the COMAN humanoid.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = sub.add_parser("info", help="print the COMAN model's facts")
    info.set_defaults(func=_cmd_info)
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
