"""Console script ``vplus-bridge``: ``demo`` (the main job) and, with the service, ``serve``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _demo(args: argparse.Namespace) -> int:
    from vplus_bridge.demo.report import run_in_process_demo

    return run_in_process_demo(args.out, seeds=args.seeds)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vplus-bridge", description="Active damping of oscillating DLOs.")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="reproduce the seed's experiment on its three strips")
    demo.add_argument("--out", default="demo-output", help="folder for the table, plots and programs")
    demo.add_argument("--seeds", type=int, default=1, help="noise seeds per case")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
