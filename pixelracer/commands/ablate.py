"""`pixelracer ablate`: the paper's ablation study, trained over seeds into one study folder, then
evaluated into the ablation figure and table (docs/analysis.md, 'Ablation studies').

    pixelracer ablate --list                                     # the variants, their options, what is missing
    pixelracer ablate --study studies/monza --variants asymmetric symmetric sync_async --seeds 0 1 \\
        --hours 1 --base-option scenario=monza [--parallel 2]    # train every (variant, seed), then aggregate
    pixelracer ablate --study studies/monza --resume             # continue: finished runs are skipped
    pixelracer ablate --study studies/monza --aggregate --laps 10   # evaluate and draw only
"""
from __future__ import annotations

import argparse
import json
import sys


def add_parser(sub) -> None:
    p = sub.add_parser("ablate", help="ablation study: variants x seeds, trained, evaluated, the ablation figure",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--study", metavar="DIR", help="the study folder (study.json, DIR/<variant>/seed<k>/, ablation.*)")
    p.add_argument("--list", action="store_true", help="print the variants with their options and exit")
    p.add_argument("--variants", nargs="+", metavar="NAME", help="variants to train (--list shows them)")
    p.add_argument("--seeds", nargs="+", type=int, metavar="K", help="training seeds (default 0)")
    p.add_argument("--hours", type=float, help="wall-clock budget of each run (h)")
    p.add_argument("--epochs", type=int, help="epoch budget of each run")
    p.add_argument("--base-option", action="append", default=[], metavar="KEY=VALUE",
                   help="a `pixelracer train` option for every run (repeat it), e.g. scenario=monza num_envs=32")
    p.add_argument("--workers-ray", type=int, default=None, metavar="N",
                   help="Ray rollout workers of the workers_async / workers_sync variants (default 2)")
    p.add_argument("--parallel", type=int, default=0, metavar="N",
                   help="train the runs as Ray tasks, N at once, one CPU each (0: one after another here)")
    p.add_argument("--resume", action="store_true", help="continue an existing study (its plan must be the same)")
    p.add_argument("--aggregate", action="store_true", help="only evaluate the finished runs and write the figure")
    p.add_argument("--no-aggregate", action="store_true", help="train only; do not evaluate at the end")
    p.add_argument("--laps", type=int, default=10, help="flying laps evaluated per run (default 10)")
    p.add_argument("--cars", type=int, default=None, help="cars at once in an evaluation (default one a lap, <= 10)")
    p.add_argument("--max-lap-s", type=float, default=300.0, help="a lap longer than this ends a car's evaluation")
    p.add_argument("--policy", choices=("last", "best"), default="last",
                   help="evaluate each run's final policy (last.pt, default) or its best epoch (best.pt)")
    p.add_argument("--reevaluate", action="store_true", help="evaluate again even where a run's evaluation is kept")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def _list(workers_ray: int, as_json: bool) -> int:
    from ..analysis.ablate import describe_variants
    rows = describe_variants(workers_ray)
    if as_json:
        print(json.dumps(rows, indent=2))
        return 0
    for r in rows:
        opts = {**r["train"], **({"env": r["env"]} if r["env"] else {}),
                **({"eval_env": r["eval_env"]} if r["eval_env"] else {})}
        runs = f" (evaluates {r['runs_of']}'s runs)" if r["runs_of"] else ""
        status = "runnable" if r["runnable"] else r["needs"]
        print(f"{r['variant']:<16} {r['paper']}{runs}\n{'':<16} options {json.dumps(opts)}\n{'':<16} {status}")
        if r["note"]:
            print(f"{'':<16} note: {r['note']}")
    return 0


def run(args: argparse.Namespace) -> int:
    from ..analysis import ablate as ab
    workers_ray = args.workers_ray
    if args.list:
        return _list(workers_ray or 2, args.json)
    if not args.study:
        raise ValueError("give --study DIR (or --list)")
    if args.laps < 1:
        raise ValueError(f"--laps must be >= 1, got {args.laps}")
    log = (lambda s: print(s, file=sys.stderr)) if args.json else print
    if args.aggregate:
        summary = ab.aggregate(args.study, laps=args.laps, policy=args.policy, cars=args.cars,
                               max_lap_s=args.max_lap_s, reevaluate=args.reevaluate, log=log)
        return _report({"aggregate": summary}, args.json)
    old = ab.load_plan(args.study)
    base = dict(ab.parse_option(o) for o in args.base_option)
    if old is not None and args.resume:
        # options not given now are the study's own
        names = args.variants or list(old["variants"])
        seeds = args.seeds if args.seeds is not None else old["seeds"]
        hours = args.hours if args.hours is not None else old["budget"]["hours"]
        epochs = args.epochs if args.epochs is not None else old["budget"]["epochs"]
        base = base if args.base_option else dict(old["base_options"])
        if workers_ray is None:
            workers_ray = next((v["train"]["workers"] for v in old["variants"].values() if v["train"].get("workers")), 2)
    else:
        if not args.variants:
            raise ValueError("give --variants NAME ... for a new study (pixelracer ablate --list shows them)")
        names, seeds = args.variants, args.seeds if args.seeds is not None else [0]
        hours, epochs = args.hours or 0.0, args.epochs or 0
    plan = ab.make_plan(names, seeds, hours=hours, epochs=epochs, base=base, workers_ray=workers_ray or 2)
    try:
        result = ab.run_study(args.study, plan, resume=args.resume, parallel=args.parallel, log=log)
    except FileExistsError as exc:
        raise ValueError(str(exc)) from None
    out = {"runs": result}
    if result["interrupted"] or result["failed"]:
        log("study not complete: run the same command with --resume to continue (finished runs are skipped)")
    elif not args.no_aggregate:
        out["aggregate"] = ab.aggregate(args.study, laps=args.laps, policy=args.policy, cars=args.cars,
                                        max_lap_s=args.max_lap_s, reevaluate=args.reevaluate, log=log)
    _report(out, args.json)
    return 1 if (result["interrupted"] or result["failed"]) else 0


def _report(out: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(out, indent=2, default=str))
        return 0
    summary = out.get("aggregate")
    if summary is not None:
        from ..analysis.ablate import table_markdown
        print(table_markdown(summary))
        print(f"wrote {summary['out']['plot']}, {summary['out']['table']}, {summary['out']['json']}")
    return 0
