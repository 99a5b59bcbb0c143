"""Choose a run's policy on many laps instead of the 2-lap evaluation that picked best.pt.

A run with `--keep-policies-every N` keeps its policy (with critics) every N gradient steps in
OUT/policies/step_<steps>.pt. Each 2-lap evaluation during training is a noisy pick: an early
policy can be fastest on two laps and lose cars on ten. `select_policy` drives every candidate
the same `laps` flying laps (same starts, `evaluate_checkpoint`) and ranks them:

    rows = select_policy(kept_policies("runs/x"), laps=10)["rows"]
    rows[0]["checkpoint"]     # the fastest mean of the candidates that drove every lap valid

A candidate qualifies when all its `laps` laps were completed and valid; qualified ones rank by
their mean lap, the others after them by valid laps (more first), then mean. `pixelracer select`
is this module on the command line.
"""
from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Callable, Sequence

from ..train.checkpoint import KEPT_POLICIES_DIR

_STEP_FILE = re.compile(r"^step_(\d+)\.pt$")
ROW_KEYS = ("checkpoint", "grad_steps", "laps_requested", "laps_completed", "valid_laps", "mean_valid_lap_s",
            "best_valid_lap_s", "std_valid_lap_s", "stop_reason", "eval_wall_s")


def kept_policies(run_dir: str | os.PathLike, from_step: int = 0) -> list[str]:
    """The kept policy files of a run (OUT/policies/step_N.pt) from gradient step `from_step` on, by step."""
    folder = Path(run_dir) / KEPT_POLICIES_DIR
    if not folder.is_dir():
        raise FileNotFoundError(f"{os.fspath(run_dir)!r} has no {KEPT_POLICIES_DIR}/ folder: a run keeps its "
                                f"policies with `pixelracer train --keep-policies-every N`")
    found = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := _STEP_FILE.match(p.name)))
    picked = [os.fspath(p) for step, p in found if step >= from_step]
    if not picked:
        raise FileNotFoundError(f"no kept policies in {os.fspath(folder)!r}"
                                + (f" from step {from_step} on" if from_step and found else "")
                                + (f" (steps {found[0][0]}-{found[-1][0]})" if found else ""))
    return picked


def qualifies(row: dict) -> bool:
    """Every requested lap completed and valid."""
    return row["laps_completed"] >= row["laps_requested"] and row["valid_laps"] >= row["laps_requested"]


def rank_rows(rows: Sequence[dict]) -> list[dict]:
    """The rows ranked (a copy, with 'rank' from 1 and 'qualifies'): qualified ones by mean valid lap,
    then the rest by valid laps (more first) and mean valid lap (none: last)."""
    def key(r: dict):
        mean = r["mean_valid_lap_s"] if r["mean_valid_lap_s"] is not None else math.inf
        return (0, 0, mean) if qualifies(r) else (1, -r["valid_laps"], mean)
    ranked = [dict(r, qualifies=qualifies(r)) for r in sorted(rows, key=key)]
    for i, r in enumerate(ranked, 1):
        r["rank"] = i
    return ranked


def row_of(entry: dict) -> dict:
    """A ranking row from one checkpoint's evaluation entry (`evaluate_checkpoint(...).entry`)."""
    row = {k: entry.get(k) for k in ROW_KEYS if k != "grad_steps"}
    row["grad_steps"] = (entry.get("trained") or {}).get("grad_steps")
    row["lap_times_s"], row["valid"] = entry["lap_times_s"], entry["valid"]
    return row


def select_policy(paths: Sequence[str], laps: int = 10, cars: int | None = None, max_lap_s: float = 300.0,
                  seed: int = 0, weights: str = "average",
                  on_row: Callable[[int, int, dict], None] | None = None) -> dict:
    """Drive every checkpoint in `paths` the same `laps` flying laps and rank them (`rank_rows`).

    Returns {'rows' (ranked), 'chosen' (the first qualified checkpoint, or None), 'laps', 'seed',
    'weights', 'torch_threads' (what the policies drove on), 'reference' (the task's reference and built-in
    AI times)}. on_row(i, n, row) is called after each checkpoint (progress)."""
    from .checkpoint_eval import EVAL_TORCH_THREADS, check_same_task, evaluate_checkpoint, load
    if not paths:
        raise ValueError("give at least one checkpoint to select from")
    rows, first = [], None
    for i, path in enumerate(paths, 1):
        loaded = load(path, weights)
        if first is not None:
            check_same_task([first, loaded])      # a candidate of another task is an error before its laps
        ev = evaluate_checkpoint(loaded, laps, cars, max_lap_s, seed, weights)
        first = first or ev                       # the first candidate's task and overrides, not its policy
        rows.append(row_of(ev.entry))
        if on_row is not None:
            on_row(i, len(paths), rows[-1])
    from ..train.evaluate import reference_times
    reference = reference_times(first.task.get("scenario"), **first.overrides)
    ranked = rank_rows(rows)
    chosen = ranked[0]["checkpoint"] if ranked[0]["qualifies"] else None
    return {"rows": ranked, "chosen": chosen, "laps": laps, "seed": seed, "weights": weights,
            "torch_threads": EVAL_TORCH_THREADS, "reference": reference}
