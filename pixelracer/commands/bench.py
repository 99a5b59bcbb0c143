"""`pixelracer bench NAME [--json]`: run a benchmark and print its figures."""
from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import json
import platform

from ..bench import BENCHMARKS
from ..machine import cpu_model


def add_parser(sub) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its figures (JSON with --json)")
    bsub = p.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    for name, module in BENCHMARKS.items():
        mod = importlib.import_module(module)
        bp = bsub.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0])
        bp.add_argument("--json", action="store_true", help="print one JSON object")
        mod.add_arguments(bp)
        bp.set_defaults(func=_runner(mod))


def machine_info() -> dict:
    """What a benchmark's figures depend on: CPU model and architecture, cores, Python, torch/numba versions."""
    import os
    info = {"cpu": cpu_model(), "arch": platform.machine(), "cores": os.cpu_count(),
            "python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("numba", "torch"):
        try:
            info[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            pass
    return info


def _runner(mod):
    def run(args: argparse.Namespace) -> int:
        result = mod.run(args)
        result["machine"] = machine_info()
        if args.json:
            print(json.dumps(result, indent=2))
        else:
            for k, v in result.items():
                print(f"{k:>28}: {v}")
        return 0
    return run
