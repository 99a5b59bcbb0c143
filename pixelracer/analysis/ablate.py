"""Ablation studies (`pixelracer ablate`): the paper's conditions as named variants, each a set of
training options, trained for one budget and several seeds into one study folder, then evaluated and
drawn as the paper's ablation figure (docs/analysis.md, 'Ablation studies').

    plan = make_plan(["asymmetric", "symmetric"], seeds=[0, 1], hours=1.0, base={"scenario": "monza"})
    run_study("studies/monza", plan, resume=False)     # DIR/<variant>/seed<k>/, DIR/study.json
    aggregate("studies/monza", laps=10)                # DIR/ablation.png, ablation.md, ablation.json

A study folder:

    DIR/study.json                   the plan (variants and their options, seeds, budget, base options)
    DIR/<variant>/seed<k>/           one `pixelracer train` run folder per (variant, seed)
    DIR/<variant>/seed<k>/ablation_eval.json   its final policy's evaluation (made by aggregate)
    DIR/ablation.png, .md, .json     the figure, the table and their numbers

A run is *finished* when its summary.json says it was not interrupted; such runs are never trained
again. A run with a last.pt and no such summary was interrupted and is resumed (`resume=True`).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .checkpoint_eval import atomic_write_json

PLAN_FILE = "study.json"
EVAL_FILE = "ablation_eval.json"
OUT_PNG, OUT_MD, OUT_JSON = "ablation.png", "ablation.md", "ablation.json"
PLAN_VERSION = 1
# the TrainConfig field that would carry EnvConfig options into a run (a JSON object); see `env_supported`
ENV_OPTIONS_FIELD = "env_options"
# options the study sets itself: not allowed as --base-option
MANAGED = ("out", "resume", "seed", "hours", "epochs")


@dataclass(frozen=True)
class Variant:
    """One condition of the study.

    train: TrainConfig options; env: EnvConfig options the training env needs; eval_env: EnvConfig
    options only the evaluation changes (the policy is trained as `runs_of`'s and driven with them);
    runs_of: evaluate that variant's runs instead of training runs of its own."""

    name: str
    paper: str
    train: dict = field(default_factory=dict)
    env: dict = field(default_factory=dict)
    eval_env: dict = field(default_factory=dict)
    runs_of: str | None = None
    note: str = ""

    @property
    def run_variant(self) -> str:
        return self.runs_of or self.name


def _variants(workers_ray: int = 2) -> dict[str, Variant]:
    vs = [
        Variant("asymmetric", "ours (asymmetric; sync training, sync execution)", {"agent": "vision"},
                note="the default vision agent: image + on-board values for the actor, course points for the critic"),
        Variant("symmetric", "symmetric training", {"agent": "symmetric"},
                note="the critic sees the image instead of the course points"),
        Variant("no_acceleration", "no acceleration", {"agent": "vision"}, env={"include_acceleration": False}),
        Variant("no_velocity", "no velocity", {"agent": "vision"}, env={"include_velocity": False}),
        Variant("no_image", "no image", {"agent": "vision"}, env={"pixel_dropout_pct": 100.0},
                note="every pixel black in every frame: the actor gets no image information (the agent layer "
                     "has no actor without an image input)"),
        Variant("grayscale", "grayscale", {"agent": "vision"}, env={"grayscale": True}),
        Variant("small_image", "small image (32x32)", {"agent": "vision"}, env={"image_size": 32}),
        Variant("course_2s", "course points 2 s", {"agent": "vision"}, env={"course_horizon_s": 2.0}),
        Variant("course_4s", "course points 4 s", {"agent": "vision"}, env={"course_horizon_s": 4.0}),
        Variant("sync_async", "Sync/Async (train sync, execute in real time)", eval_env={"timing": "realtime"},
                runs_of="asymmetric",
                note="the asymmetric runs, evaluated with the env's realtime timing (latency 2-4 frames)"),
        Variant("async_async", "Async/Async (train and execute in real time)", {"agent": "vision"},
                env={"timing": "realtime"}),
        Variant("workers_async", f"asynchronous Ray training ({workers_ray} rollout workers)",
                {"agent": "vision", "workers": workers_ray},
                note="ours, not the paper's: the training pipeline's asynchrony (docs/distributed.md), sync env"),
        Variant("workers_sync", f"synchronous Ray training ({workers_ray} rollout workers)",
                {"agent": "vision", "workers": workers_ray, "sync": True},
                note="ours: every worker's chunk collected, then learned from (--sync)"),
        Variant("masked_mirror", "masked rear-view mirror", {"agent": "vision"}, env={"mirror": "masked"}),
    ]
    return {v.name: v for v in vs}


VARIANTS = _variants()   # the default table (2 Ray workers); `variants(n)` for others


def variants(workers_ray: int = 2) -> dict[str, Variant]:
    """Every variant by name (the Ray variants with `workers_ray` rollout workers)."""
    return _variants(workers_ray)


def env_supported() -> bool:
    """Whether TrainConfig can carry EnvConfig options into a run (the `env_options` field)."""
    from ..train.config import TrainConfig
    return ENV_OPTIONS_FIELD in {f.name for f in dataclasses.fields(TrainConfig)}


def missing(v: Variant) -> str | None:
    """Why the variant cannot be trained today (None: it can)."""
    if v.env and not env_supported():
        opts = ", ".join(f"{k}={v.env[k]!r}" for k in v.env)
        return (f"needs env option {opts} in training: TrainConfig has no field {ENV_OPTIONS_FIELD!r} "
                f"to pass EnvConfig options to the run")
    return None


def train_options(v: Variant) -> dict:
    """The variant's TrainConfig options (with its env options as `env_options` JSON where supported)."""
    opts = dict(v.train)
    if v.env and env_supported():
        opts[ENV_OPTIONS_FIELD] = json.dumps(v.env, sort_keys=True)
    return opts


# ---------------------------------------------------------------------------------------------
# the plan

def parse_option(text: str) -> tuple[str, Any]:
    """KEY=VALUE for a TrainConfig field (dashes or underscores), the value converted to its type."""
    from ..train.config import TrainConfig, _type_of
    if "=" not in text:
        raise ValueError(f"--base-option {text!r}: expected KEY=VALUE")
    key, value = text.split("=", 1)
    key = key.strip().lstrip("-").replace("-", "_")
    fs = {f.name: f for f in dataclasses.fields(TrainConfig)}
    if key not in fs:
        raise ValueError(f"--base-option {key!r} is not a TrainConfig option (pixelracer train --help)")
    if value.lower() in ("none", "null"):
        return key, None
    typ = _type_of(fs[key])
    if typ is bool:
        low = value.lower()
        if low not in ("1", "0", "true", "false", "yes", "no"):
            raise ValueError(f"--base-option {key}: expected true or false, got {value!r}")
        return key, low in ("1", "true", "yes")
    try:
        return key, typ(value)
    except ValueError:
        raise ValueError(f"--base-option {key}: expected {typ.__name__}, got {value!r}") from None


def make_plan(names: Sequence[str], seeds: Sequence[int], hours: float = 0.0, epochs: int = 0,
              base: Mapping[str, Any] | None = None, workers_ray: int = 2) -> dict:
    """The study's plan; checks the names, the budget, the base options and every run's TrainConfig."""
    table = variants(workers_ray)
    unknown = [n for n in names if n not in table]
    if unknown:
        raise ValueError(f"unknown variant(s) {', '.join(unknown)}; choose from {', '.join(table)}")
    if not names:
        raise ValueError("give at least one variant (--variants; --list shows them)")
    if len(set(names)) != len(names) or len(set(seeds)) != len(seeds) or not seeds:
        raise ValueError("variants and seeds must be given once each, and at least one seed")
    if not (hours > 0 or epochs > 0):
        raise ValueError("give a budget per run: --hours H or --epochs N")
    base = dict(base or {})
    for k in base:
        if k in MANAGED:
            raise ValueError(f"--base-option {k} is set by the study itself (--study, --seeds, --hours, --epochs)")
    plan_variants = {}
    for n in names:
        v = table[n]
        why = missing(v)
        if why:
            raise ValueError(f"variant {n} cannot be trained yet: {why}")
        rv = table[v.run_variant]
        if missing(rv):
            raise ValueError(f"variant {n} evaluates {rv.name}'s runs, which cannot be trained yet: {missing(rv)}")
        opts = train_options(rv)
        clash = sorted(set(opts) & set(base))
        if clash:
            raise ValueError(f"--base-option {', '.join(clash)}: set by variant {rv.name} ({opts})")
        plan_variants[n] = {"train": opts, "env": dict(rv.env), "eval_env": dict(v.eval_env), "runs_of": v.runs_of}
    plan = {"version": PLAN_VERSION, "variants": plan_variants, "seeds": [int(s) for s in seeds],
            "budget": {"hours": float(hours), "epochs": int(epochs)}, "base_options": base}
    for run in plan_runs(plan, "."):
        run_config(run["options"])       # each builds a valid TrainConfig (raises otherwise)
    return plan


def run_dir(study: str | os.PathLike, variant: str, seed: int) -> Path:
    return Path(study) / variant / f"seed{seed}"


def plan_runs(plan: dict, study: str | os.PathLike) -> list[dict]:
    """The runs to train: one per (variant that trains its own runs, seed), with their options."""
    runs, seen = [], set()
    names = list(plan["variants"])
    # a variant evaluated on another's runs needs those runs even when that variant is not listed
    for n in names:
        rv = plan["variants"][n]["runs_of"] or n
        if rv in seen:
            continue
        seen.add(rv)
        opts_train = plan["variants"][n]["train"]
        for s in plan["seeds"]:
            out = run_dir(study, rv, s)
            opts = {**plan["base_options"], **opts_train, "seed": s, "out": str(out),
                    "hours": plan["budget"]["hours"], "epochs": plan["budget"]["epochs"]}
            runs.append({"variant": rv, "seed": s, "out": str(out), "options": opts})
    return runs


def run_config(options: Mapping[str, Any]):
    """The TrainConfig of one run's options (its recipe's defaults applied)."""
    from ..train.config import with_recipe
    from ..train.recipe import needs_teacher_stage
    opts = dict(options)
    if needs_teacher_stage(opts):
        raise ValueError("the teacher-student recipe's two-stage run is not a study run: give "
                         "--base-option teacher=CKPT (a privileged checkpoint) or use --recipe paper")
    return with_recipe(opts)


def load_plan(study: str | os.PathLike) -> dict | None:
    p = Path(study) / PLAN_FILE
    if not p.is_file():
        return None
    with open(p) as f:
        return json.load(f)


def plan_difference(old: dict, new: dict) -> list[str]:
    """What differs between two plans, one line each."""
    diffs = []
    for key in ("version", "seeds", "budget", "base_options"):
        if old.get(key) != new.get(key):
            diffs.append(f"{key}: study has {old.get(key)!r}, now {new.get(key)!r}")
    ov, nv = old.get("variants", {}), new.get("variants", {})
    if sorted(ov) != sorted(nv):
        diffs.append(f"variants: study has {', '.join(ov)}, now {', '.join(nv)}")
    for n in set(ov) & set(nv):
        if ov[n] != nv[n]:
            diffs.append(f"variant {n}: study has {ov[n]}, now {nv[n]}")
    return diffs


def check_or_write_plan(study: str | os.PathLike, plan: dict, resume: bool) -> None:
    """Write study.json for a new study; for an existing one, require --resume and the same plan."""
    study = Path(study)
    old = load_plan(study)
    if old is None:
        if study.exists() and (not study.is_dir() or any(study.iterdir())):
            raise FileExistsError(f"--study {str(study)!r} exists and holds no {PLAN_FILE}; choose another folder")
        study.mkdir(parents=True, exist_ok=True)
        atomic_write_json(plan, study / PLAN_FILE)
        return
    diffs = plan_difference(old, plan)
    if diffs:
        raise ValueError(f"study {str(study)!r} was planned differently; refusing to resume it with another plan "
                         f"(use a new --study folder, or give the study's own options): " + "; ".join(diffs))
    if not resume:
        raise FileExistsError(f"study {str(study)!r} exists; pass --resume to continue it "
                              f"(finished runs are skipped) or --aggregate to evaluate it")


# ---------------------------------------------------------------------------------------------
# running

def run_state(out: str | os.PathLike) -> str:
    """finished | interrupted (a last.pt to resume from) | partial (a folder without one) | missing."""
    out = Path(out)
    summary = out / "summary.json"
    if summary.is_file() and (out / "last.pt").is_file():
        try:
            with open(summary) as f:
                if not json.load(f).get("interrupted", True):
                    return "finished"
        except (OSError, ValueError):
            pass
    if (out / "last.pt").is_file():
        return "interrupted"
    if out.exists():
        return "partial"
    return "missing"


def _train_run(options: dict) -> dict:
    """Train one run (in this process or a Ray task); returns its summary."""
    from ..train import train
    return train(run_config(options))


def _prepare(run: dict) -> dict | None:
    """The options to train a run with (resume set for an interrupted one), or None when finished."""
    state = run_state(run["out"])
    if state == "finished":
        return None
    opts = dict(run["options"])
    if state == "interrupted":
        opts["resume"] = True
    elif state == "partial":          # stopped before its first checkpoint: nothing to keep
        shutil.rmtree(run["out"])
    return opts


def run_study(study: str | os.PathLike, plan: dict, resume: bool = False, parallel: int = 0,
              train_fn: Callable[[Any], dict] | None = None, log: Callable[[str], None] = print) -> dict:
    """Train every run of the plan not finished yet: in this process one after another, or with
    `parallel` N as Ray tasks (one CPU each; runs with Ray workers of their own run here afterwards).
    `train_fn(TrainConfig) -> summary` replaces `pixelracer.train.train` (tests). Returns
    {'trained', 'skipped', 'interrupted', 'failed'} (lists of run folders; 'failed': Ray tasks that
    raised). A run that ends interrupted (Ctrl-C) stops the study; run it again with --resume."""
    check_or_write_plan(study, plan, resume)
    runs = plan_runs(plan, study)
    todo, skipped = [], []
    for run in runs:
        opts = _prepare(run)
        if opts is None:
            skipped.append(run["out"])
            log(f"{run['variant']} seed {run['seed']}: finished, skipped")
        else:
            todo.append((run, opts))
    trained, interrupted, failed = [], [], []

    def record(run, summary):
        if "error" in summary:
            failed.append(run["out"])
            log(f"{run['variant']} seed {run['seed']}: failed: {summary['error']}")
            return
        (interrupted if summary.get("interrupted") else trained).append(run["out"])
        log(f"{run['variant']} seed {run['seed']}: {'interrupted' if summary.get('interrupted') else 'finished'}, "
            f"{summary.get('epochs')} epochs, {summary.get('grad_steps')} gradient steps in {summary.get('wall_s', 0):.0f} s")

    local = list(todo)
    if parallel and parallel > 0 and train_fn is None:
        ray_runs = [(r, o) for r, o in todo if not o.get("workers")]
        local = [(r, o) for r, o in todo if o.get("workers")]
        if ray_runs:
            for run, summary in zip([r for r, _ in ray_runs], _ray_train([o for _, o in ray_runs], parallel)):
                record(run, summary)
    for run, opts in local:
        if interrupted:
            break
        log(f"{run['variant']} seed {run['seed']}: {'resuming' if opts.get('resume') else 'training'} -> {run['out']}")
        summary = train_fn(run_config(opts)) if train_fn is not None else _train_run(opts)
        record(run, summary)
    return {"trained": trained, "skipped": skipped, "interrupted": interrupted, "failed": failed}


def _ray_train(option_sets: list[dict], parallel: int) -> list[dict]:
    """Train the runs as Ray tasks, at most `parallel` at once, one CPU (and one torch thread) each."""
    import logging

    import ray
    started = False
    if not ray.is_initialized():
        ray.init(num_cpus=int(parallel), include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        started = True
    try:
        task = ray.remote(num_cpus=1)(_train_run)
        refs = [task.remote({**o, "threads": 1, "progress": False}) for o in option_sets]
        out = []
        for ref in refs:        # one failed run does not lose the others' summaries
            try:
                out.append(ray.get(ref))
            except Exception as exc:  # noqa: BLE001 - a task's error, reported per run
                out.append({"error": f"{type(exc).__name__}: {str(exc).strip().splitlines()[-1] if str(exc).strip() else ''}"})
        return out
    finally:
        if started:
            ray.shutdown()


# ---------------------------------------------------------------------------------------------
# evaluation and aggregation

def evaluate_run(out: str | os.PathLike, laps: int, eval_env: Mapping[str, Any] | None = None,
                 policy: str = "last", cars: int | None = None, max_lap_s: float = 300.0, seed: int = 0) -> dict:
    """`laps` flying laps of a run's final policy (last.pt; `policy='best'`: best.pt), with the
    evaluation's env changes `eval_env` (e.g. realtime timing); the per-run result the study keeps."""
    from .checkpoint_eval import evaluate_checkpoint, load
    path = Path(out) / f"{policy}.pt"
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint {str(path)!r} to evaluate")
    lc = load(str(path))
    if eval_env:
        lc = dataclasses.replace(lc, env_cfg=lc.env_cfg.replace(**eval_env))
    ev = evaluate_checkpoint(lc, laps=laps, cars=cars, max_lap_s=max_lap_s, seed=seed)
    e = ev.entry
    return {"checkpoint": str(path), "eval_env": dict(eval_env or {}), "laps_requested": laps,
            "lap_times_s": e["lap_times_s"], "valid": e["valid"], "laps_completed": e["laps_completed"],
            "valid_laps": e["valid_laps"], "stop_reason": e["stop_reason"], "task": e["task"],
            "overrides": {k: (str(v) if v is not None else None) for k, v in ev.overrides.items()},
            "trained": e["trained"]}


def _mean(xs: Sequence[float]) -> float | None:
    return float(np.mean(xs)) if len(xs) else None


def summarise_study(plan: dict, results: Mapping[str, Mapping[int, dict | None]],
                    reference: Mapping[str, Any] | None = None) -> dict:
    """The ablation table from the runs' evaluations: results[variant][seed] = an `evaluate_run`
    result (None: not evaluated). Per variant: the pooled valid laps' mean, median, std, best, the
    mean of the runs' means, the share of valid laps and of laps faster than the reference."""
    ref = dict(reference or {})
    ref_s = ref.get("reference_lap_s")
    rows = []
    for name in plan["variants"]:
        per = results.get(name, {})
        runs = []
        for s in plan["seeds"]:
            r = per.get(s) if s in per else per.get(str(s))
            if r is None:
                runs.append({"seed": s, "evaluated": False})
                continue
            valid = [float(t) for t, v in zip(r["lap_times_s"], r["valid"]) if v]
            runs.append({"seed": s, "evaluated": True, "laps_completed": len(r["lap_times_s"]),
                         "valid_laps": len(valid), "valid_lap_times_s": valid,
                         "mean_s": _mean(valid), "best_s": min(valid) if valid else None,
                         "stop_reason": r.get("stop_reason")})
        pooled = [t for r in runs if r["evaluated"] for t in r["valid_lap_times_s"]]
        completed = sum(r.get("laps_completed", 0) for r in runs)
        run_means = [r["mean_s"] for r in runs if r.get("mean_s") is not None]
        v = plan["variants"][name]
        rows.append({
            "variant": name, "paper": VARIANTS[name].paper if name in VARIANTS else name,
            "options": {**v["train"], **({"env": v["env"]} if v["env"] else {}),
                        **({"eval_env": v["eval_env"]} if v["eval_env"] else {})},
            "runs_of": v["runs_of"], "seeds": plan["seeds"],
            "runs_evaluated": sum(r["evaluated"] for r in runs), "laps_completed": completed,
            "valid_laps": len(pooled), "valid_share": (len(pooled) / completed) if completed else None,
            "mean_s": _mean(pooled), "median_s": float(np.median(pooled)) if pooled else None,
            "std_s": float(np.std(pooled, ddof=1)) if len(pooled) > 1 else (0.0 if pooled else None),
            "best_s": min(pooled) if pooled else None, "mean_of_runs_s": _mean(run_means),
            "share_faster_than_reference": (sum(t < ref_s for t in pooled) / len(pooled))
            if pooled and ref_s is not None else None,
            "runs": runs,
        })
    return {"plan": plan, "reference": ref, "variants": rows}


def _fmt(x: float | None, nd: int = 3) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def table_markdown(summary: dict) -> str:
    ref = summary.get("reference") or {}
    lines = ["# Ablation study", "",
             f"Seeds {summary['plan']['seeds']}, budget {summary['plan']['budget']} per run; "
             f"reference lap {_fmt(ref.get('reference_lap_s'))} s, built-in AI {_fmt(ref.get('builtin_ai_best_lap_s'))} s. "
             "Lap times are the valid flying laps of each run's evaluated policy, pooled over the seeds.", "",
             "| variant | paper's condition | runs | valid laps | mean (s) | median (s) | std (s) | best (s) | "
             "mean of runs (s) | faster than reference |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in summary["variants"]:
        share = r["share_faster_than_reference"]
        lines.append(f"| {r['variant']} | {r['paper']} | {r['runs_evaluated']}/{len(r['seeds'])} | "
                     f"{r['valid_laps']}/{r['laps_completed']} | {_fmt(r['mean_s'])} | {_fmt(r['median_s'])} | "
                     f"{_fmt(r['std_s'])} | {_fmt(r['best_s'])} | {_fmt(r['mean_of_runs_s'])} | "
                     f"{'-' if share is None else f'{100 * share:.0f} %'} |")
    return "\n".join(lines) + "\n"


def plot_ablation(summary: dict, path: str | os.PathLike) -> str:
    """The paper's ablation figure: a box of each variant's pooled valid laps, each seed's laps as
    points of its own colour, the reference lap (dotted) and built-in AI (dashed) as lines."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .lapstats import save_figure
    rows = summary["variants"]
    seeds = summary["plan"]["seeds"]
    fig, ax = plt.subplots(figsize=(max(5.0, 1.3 * len(rows) + 2), 4.5))
    colours = plt.get_cmap("tab10")
    rng = np.random.default_rng(0)
    for i, r in enumerate(rows):
        if r["valid_laps"]:
            ax.boxplot([[t for run in r["runs"] if run["evaluated"] for t in run["valid_lap_times_s"]]],
                       positions=[i], widths=0.5, showfliers=False)
        else:
            ax.text(i, 0.5, f"no valid lap\n({r['laps_completed']} completed)", transform=ax.get_xaxis_transform(),
                    ha="center", va="center", fontsize=8, color="0.4")
        for run in r["runs"]:
            if run["evaluated"] and run["valid_lap_times_s"]:
                k = seeds.index(run["seed"]) if run["seed"] in seeds else 0
                ys = run["valid_lap_times_s"]
                ax.scatter(i + rng.uniform(-0.18, 0.18, len(ys)), ys, s=12, color=colours(k % 10), alpha=0.8,
                           label=f"seed {run['seed']}", zorder=3)
    ref = summary.get("reference") or {}
    if ref.get("builtin_ai_best_lap_s") is not None:
        ax.axhline(ref["builtin_ai_best_lap_s"], ls="--", color="0.3", lw=1, label="built-in AI")
    if ref.get("reference_lap_s") is not None:
        ax.axhline(ref["reference_lap_s"], ls=":", color="k", lw=1.2, label="reference lap")
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    if uniq:
        ax.legend(uniq.values(), uniq.keys(), fontsize=8, loc="best")
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels([r["variant"] for r in rows], rotation=30, ha="right")
    ax.set_xlim(-0.6, len(rows) - 0.4)
    ax.set_ylabel("lap time (s), valid laps")
    ax.set_title("ablation study (lower is better)")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return str(path)


def write_aggregate(study: str | os.PathLike, summary: dict) -> dict:
    """ablation.json, ablation.md and ablation.png into the study folder (each atomically)."""
    study = Path(study)
    out = {"json": str(study / OUT_JSON), "table": str(study / OUT_MD), "plot": str(study / OUT_PNG)}
    plot_ablation(summary, study / OUT_PNG)
    tmp = study / f"{OUT_MD}.tmp.{os.getpid()}"
    tmp.write_text(table_markdown(summary))
    os.replace(tmp, study / OUT_MD)
    summary["out"] = out
    atomic_write_json(summary, study / OUT_JSON)
    return out


def _mtime(path: Path) -> float | None:
    return path.stat().st_mtime if path.is_file() else None


def aggregate(study: str | os.PathLike, laps: int = 10, policy: str = "last", cars: int | None = None,
              max_lap_s: float = 300.0, seed: int = 0, reevaluate: bool = False,
              evaluator: Callable[..., dict] | None = None, reference: Mapping[str, Any] | None = None,
              log: Callable[[str], None] = print) -> dict:
    """Evaluate every finished run's policy (kept in its ablation_eval.json and reused while the laps
    and policy are the same), then write the figure and table. Unfinished runs are left out (and
    counted). `evaluator(out, laps, eval_env, policy)` replaces `evaluate_run` (tests)."""
    plan = load_plan(study)
    if plan is None:
        raise FileNotFoundError(f"no study in {str(study)!r} (missing {PLAN_FILE})")
    results: dict[str, dict[int, dict | None]] = {}
    first = None
    for name, v in plan["variants"].items():
        results[name] = {}
        rv = v["runs_of"] or name
        for s in plan["seeds"]:
            out = run_dir(study, rv, s)
            if run_state(out) != "finished":
                log(f"{name} seed {s}: run {out} not finished, left out")
                results[name][s] = None
                continue
            cache = out / (EVAL_FILE if not v["eval_env"] else f"ablation_eval_{name}.json")
            res = None
            if cache.is_file() and not reevaluate:
                with open(cache) as f:
                    res = json.load(f)
                key = res.get("evaluation") or {}
                if (key.get("laps"), key.get("policy"), key.get("max_lap_s"), key.get("seed"),
                        key.get("checkpoint_mtime")) != (laps, policy, max_lap_s, seed, _mtime(out / f"{policy}.pt")):
                    res = None          # evaluated with other settings: evaluate again
            if res is None:
                fn = evaluator or (lambda o, n, e, p: evaluate_run(o, n, e, p, cars=cars, max_lap_s=max_lap_s, seed=seed))
                res = dict(fn(out, laps, v["eval_env"], policy))
                res["evaluation"] = {"laps": laps, "policy": policy, "max_lap_s": max_lap_s, "seed": seed,
                                     "cars": cars, "eval_env": v["eval_env"],
                                     "checkpoint_mtime": _mtime(out / f"{policy}.pt")}
                atomic_write_json(res, cache)
            log(f"{name} seed {s}: {res.get('valid_laps', 0)} valid laps of {res.get('laps_completed', 0)}")
            results[name][s] = res
            first = first or res
    if reference is None:
        reference = {}
        if first is not None and first.get("task"):
            from ..train.evaluate import reference_times
            ov = {k: v for k, v in (first.get("overrides") or {}).items() if v is not None}
            reference = reference_times(first["task"].get("scenario"), **ov)
    summary = summarise_study(plan, results, reference)
    write_aggregate(study, summary)
    return summary


def describe_variants(workers_ray: int = 2) -> list[dict]:
    """Each variant's options and whether it can be trained today (`--list`)."""
    rows = []
    for v in variants(workers_ray).values():
        rv = variants(workers_ray)[v.run_variant]
        why = missing(rv)
        rows.append({"variant": v.name, "paper": v.paper, "train": dict(rv.train), "env": dict(rv.env),
                     "eval_env": dict(v.eval_env), "runs_of": v.runs_of, "runnable": why is None,
                     "needs": why, "note": v.note})
    return rows
