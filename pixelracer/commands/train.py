"""`pixelracer train`: train a QR-SAC agent (options derived from pixelracer.train.TrainConfig).

    pixelracer train --scenario monza --agent vision --preset compact --hours 2 --out runs/x
    pixelracer train --out runs/x --resume            # continue (the saved config is reused)
    pixelracer train --recipe teacher-student-v2 --agent vision --out runs/ts   # teacher, student, selection
    pixelracer train --recipe teacher-student --agent vision --hours 3 --out runs/ts   # teacher, then student

With --select-laps N (teacher-student-v2's student: 10) the run's kept policies are ranked on N
flying laps at the end (`pixelracer select`) and the fastest with every lap valid is written to
OUT/selected.pt (a two-stage run: OUT/student/selected.pt), the ranking to OUT/select.json.
"""
from __future__ import annotations

import argparse
import json
import os
import sys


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
    from ..train.recipe import check_teachers_option, needs_teacher_stage, stage_configs, train_teacher_student
    given = given_options(args)
    two_stage = os.path.join(given.get("out", TrainConfig.out), "recipe.json")
    if given.get("resume") and os.path.isfile(two_stage):
        with open(two_stage) as f:
            given = {**json.load(f), **{k: v for k, v in given.items() if k != "resume"}}
    check_teachers_option(given)
    if needs_teacher_stage(given):
        summaries = train_teacher_student(given)
        if not args.json:
            _report_stages(summaries)
        if "student" in summaries and not summaries["student"].get("interrupted"):
            selection = select_kept_policies(stage_configs(given)[1], quiet=args.json)
            if selection is not None:
                summaries["selection"] = selection
        if args.json:
            print(json.dumps(summaries, indent=2, default=str))
        return 0
    if given.get("resume"):
        out = given.get("out", TrainConfig.out)
        saved = os.path.join(out, "config.json")
        if not os.path.isfile(saved):
            raise FileNotFoundError(f"--resume: no run in {out!r} (missing {saved})")
        with open(saved) as f:
            base = json.load(f)
        # the saved run's settings, with the budget/evaluation options given now on top; a branch
        # continues from its own last.pt, not from the snapshot it started from
        base.pop("branch_from", None)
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
    selection = None if summary["interrupted"] else select_kept_policies(cfg, quiet=args.json)
    if args.json:
        print(json.dumps(dict(summary, selection=selection) if selection else summary, indent=2, default=str))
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


def _report_stages(summaries: dict) -> None:
    for name, s in summaries.items():
        last = s.get("last_eval") or {}
        best = last.get("eval_best_valid_lap_s")
        print(f"{name}: {'interrupted' if s['interrupted'] else 'finished'}, {s['epochs']} epochs, "
              f"{s['grad_steps']:,} gradient steps in {s['wall_s']:.0f} s; checkpoint {s['checkpoint']}"
              + (f"; last evaluation's best valid lap {best:.3f} s" if best is not None else ""))


SELECTED_POLICY, SELECT_RESULT = "selected.pt", "select.json"


def select_kept_policies(cfg, quiet: bool = False) -> dict | None:
    """With --select-laps N: rank the run's kept policies on N flying laps (`pixelracer select`), export
    the fastest with every lap valid to OUT/selected.pt and write the ranking to OUT/select.json (done
    once: a finished selection is read back). Returns the ranking, or None without --select-laps.
    quiet: no progress lines."""
    if not cfg.select_laps:
        return None
    from ..analysis.checkpoint_eval import atomic_write_json
    from ..analysis.select import kept_policies, select_policy
    from ..train.checkpoint import export_policy
    from .select import print_row
    done = os.path.join(cfg.out, SELECT_RESULT)
    if os.path.isfile(done):
        with open(done) as f:
            return json.load(f)
    try:
        paths = kept_policies(cfg.out, cfg.select_from_step)
    except FileNotFoundError as exc:      # a run on a wall-clock budget that ended before its first kept policy
        print(f"selection skipped: {exc}; the run's own checkpoints are {os.path.join(cfg.out, 'best.pt')} and "
              f"{os.path.join(cfg.out, 'last.pt')}", file=sys.stderr)
        return None
    if not quiet:
        print(f"choosing among {len(paths)} kept policies on {cfg.select_laps} laps each (pixelracer select):")

    def progress(i: int, n: int, row: dict) -> None:
        if not quiet:
            print(f"[{i}/{n}] ", end="")
            print_row(row)

    result = select_policy(paths, cfg.select_laps, max_lap_s=cfg.eval_max_lap_s, on_row=progress)
    if result["chosen"]:
        result["exported"] = export_policy(result["chosen"], os.path.join(cfg.out, SELECTED_POLICY))
    atomic_write_json(result, done)
    if not quiet:
        print_selection(result, cfg)
    return result


def print_selection(result: dict, cfg) -> None:
    """One line: the chosen policy and where it was exported, or that none drove every lap valid."""
    if result["chosen"]:
        best = result["rows"][0]
        print(f"selected: {result['chosen']} ({best['valid_laps']}/{result['laps']} valid, mean "
              f"{best['mean_valid_lap_s']:.3f} s) -> {result['exported']['checkpoint']}")
    else:
        print(f"selected: none: no kept policy drove all {result['laps']} laps valid (ranking in "
              f"{os.path.join(cfg.out, SELECT_RESULT)})", file=sys.stderr)
