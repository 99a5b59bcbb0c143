"""`pixelracer select`: rank a run's kept policies on many flying laps and choose one.

    pixelracer train ... --keep-policies-every 2000 --out runs/x
    pixelracer select --run runs/x --laps 10 --cars 10 [--from-step 6000] [--include-run-files]
                      [--export policies/x.pt [--with-critics]] [--out select.json] [--json]
    pixelracer select --checkpoint A.pt B.pt ... --laps 10

The 2-lap evaluation at each epoch end (best.pt) is a noisy pick: an early policy can be fastest on
two laps and lose cars on ten. This drives every candidate the same --laps laps (same starts, the
deterministic averaged actor, as `pixelracer eval`) and ranks them: candidates with every lap valid
by their mean lap, then the rest. The first of those with every lap valid is chosen; --export writes
it as a policy file (`pixelracer export`). Nothing is written to the lap store.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

from .options import positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("select", help="rank a run's kept policies on many laps and choose the fastest valid one",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--run", metavar="DIR", help="a run folder with kept policies (OUT/policies/step_N.pt, "
                                                  "from `pixelracer train --keep-policies-every N`)")
    src.add_argument("--checkpoint", action="extend", nargs="+", metavar="FILE",
                     help="the candidates themselves (checkpoints or policy files of one task)")
    p.add_argument("--from-step", type=int, default=0, help="with --run: only policies kept at or after this "
                                                            "gradient step (default: all)")
    p.add_argument("--include-run-files", action="store_true",
                   help="with --run: add the run's best.pt and last.pt to the candidates")
    p.add_argument("--laps", type=int, default=10, help="flying laps of each candidate (default 10)")
    p.add_argument("--cars", type=int, default=None, help="cars driving at once (default: one a lap, at most 10)")
    p.add_argument("--max-lap-s", type=positive_float, default=300.0,
                   help="a lap longer than this ends a car's run (s)")
    p.add_argument("--seed", type=int, default=0, help="seeds the cars' starts (the same for every candidate)")
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="the averaged actor (default, as the run's evaluations) or the current one")
    p.add_argument("--export", metavar="FILE", help="write the chosen policy here as a policy file (.pt)")
    p.add_argument("--with-critics", action="store_true",
                   help="with --export: keep its critics (a teacher file for `train --teacher`)")
    p.add_argument("--out", metavar="FILE", help="write the ranking as JSON to this file (atomically)")
    p.add_argument("--json", action="store_true", help="print the ranking as one JSON object")
    p.set_defaults(func=run)


def candidates(args: argparse.Namespace) -> list[str]:
    """The checkpoints to rank, from --run (its kept policies, and best/last with --include-run-files)
    or --checkpoint."""
    from ..analysis.select import kept_policies
    if args.checkpoint:
        if args.from_step or args.include_run_files:
            raise ValueError("--from-step and --include-run-files go with --run, not --checkpoint")
        missing = [c for c in args.checkpoint if not os.path.isfile(c)]
        if missing:
            raise FileNotFoundError(f"no such checkpoint: {', '.join(missing)}")
        return list(args.checkpoint)
    if args.from_step < 0:
        raise ValueError(f"--from-step must be a gradient step >= 0, got {args.from_step}")
    paths = kept_policies(args.run, args.from_step)
    if args.include_run_files:
        paths += [p for p in (os.path.join(args.run, n) for n in ("best.pt", "last.pt")) if os.path.isfile(p)]
    return paths


def _fmt(t) -> str:
    return "-" if t is None else f"{t:.3f}"


def print_row(r: dict) -> None:
    mark = "*" if r.get("qualifies") else " "
    rank = f"{r['rank']:>3}" if "rank" in r else "   "
    print(f"{rank}{mark} {r['checkpoint']}  step {r['grad_steps'] or '-':>7}  valid {r['valid_laps']:>2}/"
          f"{r['laps_requested']:<2} (completed {r['laps_completed']:>2})  mean {_fmt(r['mean_valid_lap_s'])} s  "
          f"best {_fmt(r['best_valid_lap_s'])} s  std {_fmt(r['std_valid_lap_s'])} s")


def run(args: argparse.Namespace) -> int:
    from ..analysis.checkpoint_eval import atomic_write_json
    from ..analysis.select import select_policy
    if args.laps < 1:
        raise ValueError(f"--laps must be >= 1, got {args.laps}")
    if args.with_critics and not args.export:
        raise ValueError("--with-critics goes with --export FILE")
    if args.export and not args.export.endswith(".pt"):
        raise ValueError(f"--export {args.export!r}: a policy file ends in .pt")
    paths = candidates(args)

    def progress(i: int, n: int, row: dict) -> None:
        if not args.json:
            print(f"[{i}/{n}] ", end="")
            print_row(row)

    result = select_policy(paths, args.laps, args.cars, args.max_lap_s, args.seed, args.weights, on_row=progress)
    if args.export and result["chosen"]:
        from ..train.checkpoint import export_policy
        result["exported"] = export_policy(result["chosen"], args.export, with_critics=args.with_critics)
    if args.out:
        atomic_write_json(result, args.out)
    if args.json:
        print(json.dumps(result, indent=2, default=str))
    else:
        print("ranked (* every lap valid):")
        for r in result["rows"]:
            print_row(r)
        ai = (result["reference"] or {}).get("builtin_ai_best_lap_s")
        if result["chosen"]:
            best = result["rows"][0]
            gap = f" ({best['mean_valid_lap_s'] - ai:+.3f} s to the built-in AI's {ai:.3f} s)" if ai else ""
            print(f"chosen: {result['chosen']}, mean {best['mean_valid_lap_s']:.3f} s over {args.laps} valid laps{gap}")
        else:
            print(f"chosen: none: no candidate drove all {args.laps} laps valid")
        if result.get("exported"):
            print(f"exported: {result['exported']['checkpoint']}")
    if args.export and not result["chosen"]:
        print(f"pixelracer select: nothing exported to {args.export}: no candidate drove every lap valid",
              file=sys.stderr)
        return 1
    return 0
