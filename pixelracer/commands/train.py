"""`pixelracer train`: train a QR-SAC agent (options derived from pixelracer.train.TrainConfig).

    pixelracer train --scenario monza --agent vision --preset compact --hours 2 --out runs/x
    pixelracer train --out runs/x --resume            # continue (the saved config is reused)
    pixelracer train --recipe teacher-student --agent vision --hours 3 --out runs/ts   # teacher, then student
"""
from __future__ import annotations

import argparse
import json
import os


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train a QR-SAC agent (vision, symmetric or privileged)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    from ..train.config import add_arguments
    add_arguments(p)
    p.add_argument("--json", action="store_true", help="print the final summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..train.config import TrainConfig, given_options, with_recipe
    from ..train.loop import train
    from ..train.recipe import needs_teacher_stage, train_teacher_student
    given = given_options(args)
    two_stage = os.path.join(given.get("out", TrainConfig.out), "recipe.json")
    if given.get("resume") and os.path.isfile(two_stage):
        with open(two_stage) as f:
            given = {**json.load(f), **{k: v for k, v in given.items() if k != "resume"}}
    if needs_teacher_stage(given):
        return _report_stages(train_teacher_student(given), args.json)
    if given.get("resume"):
        out = given.get("out", TrainConfig.out)
        saved = os.path.join(out, "config.json")
        if not os.path.isfile(saved):
            raise FileNotFoundError(f"--resume: no run in {out!r} (missing {saved})")
        with open(saved) as f:
            base = json.load(f)
        # the saved run's settings, with the budget/evaluation options given now on top
        base.update(given)
        cfg = TrainConfig.from_dict(base)
    else:
        cfg = with_recipe(given)
    try:
        summary = train(cfg)
    except FileExistsError as exc:
        raise ValueError(str(exc)) from None
    except MemoryError as exc:
        raise ValueError(str(exc)) from None
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    else:
        last = summary.get("last_eval") or {}
        print(f"{'interrupted' if summary['interrupted'] else 'finished'}: {summary['epochs']} epochs, "
              f"{summary['env_steps']:,} env steps, {summary['grad_steps']:,} gradient steps in "
              f"{summary['wall_s']:.0f} s; checkpoint {summary['checkpoint']}")
        if last.get("eval_best_valid_lap_s") is not None:
            print(f"last evaluation: best valid lap {last['eval_best_valid_lap_s']:.3f} s")
        elif "eval_progress_m" in last:
            print(f"last evaluation: progress {last['eval_progress_m']:.0f} m, no valid lap yet")
    return 0


def _report_stages(summaries: dict, as_json: bool) -> int:
    if as_json:
        print(json.dumps(summaries, indent=2, default=str))
        return 0
    for name, s in summaries.items():
        last = s.get("last_eval") or {}
        best = last.get("eval_best_valid_lap_s")
        print(f"{name}: {'interrupted' if s['interrupted'] else 'finished'}, {s['epochs']} epochs, "
              f"{s['grad_steps']:,} gradient steps in {s['wall_s']:.0f} s; checkpoint {s['checkpoint']}"
              + (f"; last evaluation's best valid lap {best:.3f} s" if best is not None else ""))
    return 0
