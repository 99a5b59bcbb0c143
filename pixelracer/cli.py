"""The `pixelracer` command line: a thin shell over the library's layers.

Each subcommand lives in `pixelracer/commands/<name>.py` with `add_parser(subparsers)` and
`run(args) -> int`; add its module name to COMMANDS to register it.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = ["info", "bench", "render", "train", "eval", "export", "reference", "video", "laps", "gradcam", "perturb", "curves", "ablate", "drive", "report", "compare", "select"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pixelracer", description="pixelracer: racing simulator and vision-based RL agent")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"pixelracer.commands.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, KeyError, FileNotFoundError) as exc:
        # data-file and name errors carry their own explanation; show it without a traceback
        print(f"pixelracer {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
