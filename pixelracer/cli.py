"""The `pixelracer` command line: a thin shell over the library's layers.

Each subcommand lives in `pixelracer/commands/<name>.py` with `add_parser(subparsers)` and
`run(args) -> int`; add its module name to COMMANDS to register it.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

COMMANDS = ["info", "bench", "render", "train", "eval", "export", "reference", "video", "laps", "gradcam", "perturb", "curves", "ablate", "drive", "report", "compare", "select"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pixelracer", description="pixelracer: racing simulator and vision-based RL agent")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"pixelracer.commands.{name}").add_parser(sub)
    return parser


# Commands whose speed is the learner's: their torch threads keep OpenMP's default busy-wait.
BUSY_WAIT_COMMANDS = ("train", "bench", "ablate")


def quiet_idle_threads(argv: list[str]) -> bool:
    """Let torch's idle OpenMP threads sleep (OMP_WAIT_POLICY=PASSIVE) for every command but training
    and benchmarks, unless the caller set the policy; returns whether it was set.

    OpenMP's threads spin while they wait. Two processes of two threads each on two cores then spend
    most of their time spinning against each other: on the project's 2-core VM a 10-lap evaluation
    took 53 s beside another one instead of 16 s alone, and a Monza training epoch beside an
    evaluation 160 s instead of 30 s. Sleeping threads cost a vision evaluation nothing alone (15 s)
    and leave it 17 s beside another, but cost the learner about 15 % alone, so training keeps the
    default (docs/evaluation.md, "Torch threads"). The actions are the same to the last bit. libgomp
    reads the variable once, when torch loads, so a process that has already imported torch (a test
    calling `main`) is left as it is."""
    command = next((a for a in argv if not a.startswith("-")), None)
    if command is None or command in BUSY_WAIT_COMMANDS or "OMP_WAIT_POLICY" in os.environ:
        return False
    if "torch" in sys.modules:
        return False
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    return True


def main(argv: list[str] | None = None) -> int:
    quiet_idle_threads(sys.argv[1:] if argv is None else argv)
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
