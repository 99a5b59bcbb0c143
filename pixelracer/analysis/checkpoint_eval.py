"""Evaluate trained checkpoints as the paper does: many flying laps of each policy (batched, K cars at
once), pooled over checkpoints (the best policy of each of several seeds), with lap statistics
against the reference lap and the built-in AI, the lap store and a distribution plot.

    report, evaluated = evaluate_checkpoints(["runs/s0/best.pt", "runs/s1/best.pt"], laps=100, cars=10)
    report["stats"]["vs"]["reference"]["p_value"]        # one-sided Wilcoxon against the reference lap
    store_laps(evaluated, db=None)                         # every lap into the lap store
    write_outputs(report, "eval/")                         # eval/eval.json and eval/laps.png, atomically

`pixelracer eval` is this module on the command line (pixelracer/commands/eval.py).
"""
from __future__ import annotations

import json
import os
import uuid
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterator, Sequence

from .evaluate import BatchedLaps, batched_flying_laps
from .lapstats import lap_statistics, plot_lap_distributions

MAX_DEFAULT_CARS = 10
EVAL_JSON = "eval.json"
EVAL_PLOT = "laps.png"
EVAL_TORCH_THREADS = 2
"""Torch threads while a checkpoint's policy drives its laps, whatever the caller's setting or the machine's
cores: torch splits a convolution's and a matrix product's sums by thread, so another thread count rounds the
actions differently, and a vision policy's lap at the grip limit can turn on that (measured, 2026-12-22: a
Tokyo vision policy's ten laps were 10/10 valid on one thread and 9/10 on two, the first eight laps equal;
`policies/monza_vision.pt` 108.81 s on one thread, 108.88 s on two). Two is the count every shipped policy's
evaluation was measured with (the torch default on the project's 2-core VMs), so those numbers hold on any
machine with the same kind of CPU."""


def default_cars(laps: int) -> int:
    """Cars driven at once when not given: one a lap, at most 10."""
    return max(1, min(int(laps), MAX_DEFAULT_CARS))


@dataclass
class CheckpointLaps:
    """One checkpoint's evaluation: its report entry, its cars' laps and the task it drove."""

    path: str
    entry: dict
    batch: BatchedLaps
    task: dict
    weights: str
    overrides: dict
    """the track, car and tyre the checkpoint's env config sets over its scenario's (None: the scenario's)"""


@dataclass
class LoadedCheckpoint:
    """A checkpoint ready to drive: its policy, the checkpoint dict and its env config."""

    path: str
    policy: Any
    ck: dict
    env_cfg: Any

    @property
    def task(self) -> dict:
        return {"scenario": self.env_cfg.scenario, **self.env_cfg.resolved()}


def load(path: str, weights: str = "average") -> LoadedCheckpoint:
    """A checkpoint's policy (`weights`: average or current actor) and env config."""
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    policy, ck = policy_from_checkpoint(path, weights=weights)
    return LoadedCheckpoint(path=path, policy=policy, ck=ck, env_cfg=env_config_from_checkpoint(ck))


def _check_counts(laps: int, cars: int | None) -> int:
    """The cars to drive (default one a lap, at most 10); --laps or --cars below 1 is a ValueError."""
    if laps < 1:
        raise ValueError(f"--laps must be >= 1, got {laps}")
    cars = default_cars(laps) if cars is None else cars
    if cars < 1:
        raise ValueError(f"--cars must be >= 1, got {cars}")
    return cars


def evaluate_checkpoint(checkpoint: str | LoadedCheckpoint, laps: int = 10, cars: int | None = None,
                        max_lap_s: float = 300.0, seed: int = 0, weights: str = "average",
                        trajectories: bool = False) -> CheckpointLaps:
    """`laps` flying laps of a checkpoint's deterministic policy (a path, or `load`'s result), up
    to `cars` cars at once."""
    cars = _check_counts(laps, cars)
    lc = checkpoint if isinstance(checkpoint, LoadedCheckpoint) else load(checkpoint, weights)
    with torch_threads(EVAL_TORCH_THREADS):
        batch = batched_flying_laps(lc.env_cfg, lc.policy, laps, cars, max_lap_s=max_lap_s, seed=seed,
                                    trajectories=trajectories)
    res = batch.summary()
    ck = lc.ck
    state = ck.get("train_state", {})
    entry = {
        "checkpoint": lc.path, "agent": ck["agent_config"]["variant"], "preset": ck["agent_config"]["preset"],
        "weights": lc.policy.weights, "task": lc.task,
        "trained": {k: state.get(k) for k in ("epoch", "env_steps", "grad_steps", "wall_s")},
        "laps_requested": laps, "cars": len(batch.results), **_lap_fields(res),
        "progress_m": res["progress_m"], "stop_reason": res["stop_reason"], "stop": res["stop"],
        "protocol": res["protocol"], "per_car": res["cars"], "eval_wall_s": res["eval_wall_s"],
        "torch_threads": EVAL_TORCH_THREADS,
    }
    return CheckpointLaps(path=lc.path, entry=entry, batch=batch, task=lc.task, weights=lc.policy.weights,
                          overrides={k: getattr(lc.env_cfg, k) for k in ("track", "car", "tyre")})


@contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with `n` torch threads, then give the caller's count back (a training that selects
    its kept policies at its end goes on with its own)."""
    import torch
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _lap_fields(res: dict) -> dict:
    """The per-lap fields of an evaluation result, under the names `pixelracer eval` reports."""
    return {"lap_times_s": res["lap_times"], "valid": res["valid"], "lap_car": res["lap_car"],
            "sector_times_s": res["sector_times"],
            # per lap: seconds with the car off the course and in wall contact (why a lap is invalid)
            "off_course_s": res["off_course_s"], "wall_contact_s": res["wall_s"],
            # ... and where: per lap, the stretches [from, to] in metres from the line
            "off_course_at_m": res["off_course_at"], "wall_contact_at_m": res["wall_at"],
            "laps_completed": res["laps_completed"], "valid_laps": res["valid_laps"],
            "best_valid_lap_s": res["best_valid_lap_s"], "mean_valid_lap_s": res["mean_valid_lap_s"],
            "std_valid_lap_s": res["std_valid_lap_s"]}


def _common(values: list) -> Any:
    """The value every checkpoint shares, else the list of them (one a checkpoint)."""
    return values[0] if all(v == values[0] for v in values) else values


def check_same_task(checkpoints: Sequence[LoadedCheckpoint | CheckpointLaps]) -> dict:
    """The task every checkpoint drives (track, car, tyre, condition); pooling different ones is an error."""
    def key(c):
        return tuple(str(c.task[k]) for k in ("track", "car", "tyre", "condition"))
    first = checkpoints[0]
    for c in checkpoints[1:]:
        if key(c) != key(first):
            raise ValueError(f"pooled checkpoints must drive the same task: {first.path} drives "
                             f"{'/'.join(key(first))}, {c.path} drives {'/'.join(key(c))}")
    return first.task


def pool(evaluated: Sequence[CheckpointLaps], ref: dict) -> dict:
    """The pooled report: every checkpoint's laps together, statistics against the reference and
    built-in AI (over the valid laps), the gaps of the best valid lap, and each checkpoint's entry."""
    from ..train.evaluate import compare, summarise
    entries = [ev.entry for ev in evaluated]
    laps = {k: [x for e in entries for x in e[k]] for k in ("lap_times_s", "valid", "lap_car", "sector_times_s",
                                                          "off_course_s", "wall_contact_s", "off_course_at_m",
                                                          "wall_contact_at_m")}
    res = summarise({"lap_times": laps["lap_times_s"], "valid": laps["valid"]})
    early = [i for i, e in enumerate(entries) if e["stop_reason"] != "laps done"]
    stop = {**entries[early[0]]["stop"], "checkpoint": entries[early[0]]["checkpoint"]} if early else \
        {"reason": "laps done"}
    valid_times = [t for t, v in zip(res["lap_times"], res["valid"]) if v]
    references = {"reference": ref.get("reference_lap_s"), "builtin_ai": ref.get("builtin_ai_best_lap_s")}
    return {
        "checkpoint": entries[0]["checkpoint"] if len(entries) == 1 else [e["checkpoint"] for e in entries],
        **{k: _common([e[k] for e in entries]) for k in ("agent", "preset", "weights", "trained")},
        "task": entries[0]["task"], "laps_requested": sum(e["laps_requested"] for e in entries),
        "laps_per_checkpoint": entries[0]["laps_requested"], "cars": entries[0]["cars"],
        **laps, "lap_checkpoint": [i for i, e in enumerate(entries) for _ in e["lap_times_s"]],
        **{k: res[k] for k in ("laps_completed", "valid_laps", "best_valid_lap_s", "mean_valid_lap_s",
                               "std_valid_lap_s")},
        "progress_m": sum(e["progress_m"] for e in entries) / len(entries),
        "stop_reason": entries[early[0]]["stop_reason"] if early else "laps done", "stop": stop,
        "protocol": entries[0]["protocol"],
        "stats": lap_statistics(valid_times, references),
        "reference": ref, **compare(res, ref),
        "eval_wall_s": round(sum(e["eval_wall_s"] for e in entries), 3),
        "torch_threads": _common([e["torch_threads"] for e in entries]),
        "checkpoints": entries,
    }


def evaluate_checkpoints(paths: Sequence[str], laps: int = 10, cars: int | None = None, max_lap_s: float = 300.0,
                         seed: int = 0, weights: str = "average", trajectories: bool = False,
                         reference: dict | None = None) -> tuple[dict, list[CheckpointLaps]]:
    """(report, evaluations): `laps` laps of each checkpoint (same starts for each), pooled.

    reference: the comparison ({'reference_lap_s', 'builtin_ai_best_lap_s', ...}); default the
    task's own from the reference layer (`pixelracer.train.evaluate.reference_times`)."""
    if not paths:
        raise ValueError("give at least one --checkpoint")
    cars = _check_counts(laps, cars)
    loaded = [load(p, weights) for p in paths]  # every file and task checked before the first lap
    task = check_same_task(loaded)
    evaluated = [evaluate_checkpoint(lc, laps, cars, max_lap_s, seed, weights, trajectories) for lc in loaded]
    if reference is None:
        from ..train.evaluate import reference_times
        reference = reference_times(task.get("scenario"), **evaluated[0].overrides)
    return pool(evaluated, reference), evaluated


# ---------------------------------------------------------------------------------------------
# the lap store and the files

def store_laps(evaluated: Sequence[CheckpointLaps], db: str | os.PathLike | None = None,
               seed: int = 0) -> dict:
    """Record every lap into the lap store (`record_flying_laps`, one run a car and checkpoint, all
    sharing one `eval_id` in their meta); returns {'db', 'laps', 'eval_id'}. No laps: nothing is opened."""
    from .lapstore import default_db_path
    from .recording import DriverInfo, record_flying_laps
    eval_id = uuid.uuid4().hex
    stored = 0
    for ci, ev in enumerate(evaluated):
        driver = DriverInfo.policy(ev.path)
        for car, res in enumerate(ev.batch.results):
            if not res.lap_times:
                continue
            trajs = ev.batch.trajectories[car] if ev.batch.trajectories else None
            meta = {"eval_id": eval_id, "checkpoint_index": ci, "car": car, "cars": len(ev.batch.results),
                    "seed": seed, "weights": ev.weights, "protocol": ev.batch.protocol,
                    "start": asdict(ev.batch.starts[car])}
            stored += len(record_flying_laps(db, res, driver, ev.task, trajectories=trajs,
                                             run_id=f"{eval_id}-c{ci}-car{car}", meta=meta))
    return {"db": os.fspath(db) if db is not None else str(default_db_path()), "laps": stored, "eval_id": eval_id}


def plot_groups(report: dict) -> dict[str, list[float]]:
    """The valid laps of each checkpoint (and all of them pooled, for several), by a short label."""
    groups: dict[str, list[float]] = {}
    for i, e in enumerate(report["checkpoints"]):
        p = Path(e["checkpoint"])
        label = f"{p.parent.name}/{p.name}" if p.parent.name else p.name
        if label in groups:
            label = f"{label} [{i}]"
        groups[label] = [t for t, v in zip(e["lap_times_s"], e["valid"]) if v]
    if len(report["checkpoints"]) > 1:
        groups["pooled"] = [t for t, v in zip(report["lap_times_s"], report["valid"]) if v]
    return groups


def prepare_out_dir(out_dir: str | os.PathLike) -> Path:
    """Create the output folder (and its parents); a file in its place is an error."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    return out


def write_outputs(report: dict, out_dir: str | os.PathLike) -> dict:
    """Write the lap-time plot and eval.json into `out_dir` (each a temp file renamed into place);
    adds and returns report['out'] = {'json', 'plot'}."""
    out = prepare_out_dir(out_dir)
    ref = report.get("reference") or {}
    task = report["task"]
    title = (f"{task.get('scenario') or task['track']}: {task['car']}, {task['tyre']} "
             f"(valid laps, {report['valid_laps']} of {report['laps_completed']})")
    plot = plot_lap_distributions(plot_groups(report), out / EVAL_PLOT, reference_s=ref.get("reference_lap_s"),
                                  builtin_ai_s=ref.get("builtin_ai_best_lap_s"), title=title)
    report["out"] = {"json": str(out / EVAL_JSON), "plot": plot}
    atomic_write_json(report, out / EVAL_JSON)
    return report["out"]


def atomic_write_json(obj: Any, path: str | os.PathLike) -> None:
    """JSON to a temporary file beside `path`, then renamed into place."""
    path = os.fspath(path)
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=2, default=str)
            f.write("\n")
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)

