"""What goes into a report of a run, a study or a scenario, and the page that shows it.

    from pixelracer.report.build import build_report, write_report
    page = build_report("runs/x", db="laps.sqlite")      # or a study folder, or "monza"
    write_report(page, "report.html")

- a **run** (a folder of `pixelracer train`: config.json, history.json, checkpoints): its summary and
  configuration, the training curves, the evaluation laps against the built-in AI and the reference
  lap (eval.json files in the folder, else the epochs' evaluations), the leaderboard of its course
  from the lap store (its own checkpoints marked), a GIF of its best checkpoint's lap, and every
  figure in the folder;
- a **study** (a folder of `pixelracer eval --out`, `perturb --out` or `gradcam --out`): its
  tables and figures, the leaderboard of its course and a GIF of the course's best stored lap;
- a **scenario** (monza, tokyo, spa): the reference lap and the built-in AI, the reference figure,
  the leaderboard and a GIF of its best stored lap (or of the built-in AI's).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from . import html as H

FIGURE_SUFFIXES = (".png", ".gif", ".jpg", ".jpeg", ".svg")
MAX_FIGURES = 40
MAX_FIGURE_BYTES = 4_000_000
SKIP_DIRS = {"tb", "__pycache__"}


@dataclass(frozen=True)
class Target:
    """What a report is of: kind 'run', 'study' or 'scenario', and the folder or the scenario's name."""

    kind: str
    path: Path | None = None
    scenario: str | None = None


@dataclass(frozen=True)
class Options:
    """How much a report does: the GIF (its size in pixels and length in seconds), the reference and
    built-in AI (computed for the task; seconds on the oval, about 15 s for a scenario)."""

    gif: bool = True
    gif_size: int = 96
    gif_seconds: float = 5.0
    reference: bool = True


def classify(target: str) -> Target:
    """A run folder (config.json or history.json), a study folder (eval.json, perturb_*.json,
    gradcam.json) or a scenario name; anything else is a ValueError / FileNotFoundError saying which."""
    from ..scenarios import SCENARIOS
    path = Path(target)
    if path.is_dir():
        if (path / "config.json").is_file() or (path / "history.json").is_file():
            return Target("run", path)
        if (path / "eval.json").is_file() or (path / "gradcam.json").is_file() or any(path.glob("perturb_*.json")):
            return Target("study", path)
        raise ValueError(f"{target!r} is neither a run folder (config.json, history.json of pixelracer train) nor a "
                         "study folder (eval.json, perturb_*.json or gradcam.json)")
    if target in SCENARIOS:
        return Target("scenario", scenario=target)
    if path.exists():
        raise ValueError(f"{target!r} is a file: give a run or study folder, or a scenario ({', '.join(SCENARIOS)})")
    raise FileNotFoundError(f"{target!r} is no folder and no scenario (scenarios: {', '.join(SCENARIOS)})")


def build_report(target: str, db: str | os.PathLike | None = None, options: Options | None = None,
                 progress: Callable[[str], None] | None = None) -> H.Page:
    """The report's page (see the module docstring); `db`: the lap store (None: the default file)."""
    options = options or Options()
    t = classify(target)
    say = progress or (lambda msg: None)
    builder = {"run": _run_page, "study": _study_page, "scenario": _scenario_page}[t.kind]
    return builder(t, db, options, say)


def write_report(page: H.Page, out: str | os.PathLike) -> str:
    """Write the page to `out` through a temporary file (a reader never sees half a page)."""
    out = os.fspath(out)
    tmp = f"{out}.tmp.{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(page.render())
    os.replace(tmp, out)
    return out


# ---------------------------------------------------------------------------------------------
# shared pieces

def _subtitle(what: str) -> str:
    from ..analysis.lapstore import code_version, git_commit
    commit = git_commit()
    return (f"{what} - generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} by pixelracer "
            f"{code_version()}" + (f" ({commit[:10]})" if commit else ""))


def _load_json(path: Path) -> Any:
    try:
        with open(path) as f:
            return json.load(f)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(path)!r} is not a JSON file: {exc}") from None


def _lap(t: float | None) -> str:
    from ..drive.session import lap_text
    return lap_text(t)


def _num(v: Any, digits: int = 3) -> str:
    return "-" if v is None else (f"{v:.{digits}f}" if isinstance(v, float) else str(v))


def _gap(t: float | None, ref: float | None) -> str:
    if t is None or ref is None:
        return "-"
    return f"{t - ref:+.3f} s ({100 * (t / ref - 1):+.1f} %)"


def task_of(d: dict) -> dict[str, Any]:
    """scenario, track, car, tyre, condition of a config or an eval's task (the scenario's where not given)."""
    from ..env import EnvConfig
    scenario = d.get("scenario") or None
    cfg = EnvConfig(scenario=scenario, **{k: d.get(k) or None for k in ("track", "car", "tyre", "condition")})
    return {"scenario": scenario, **cfg.resolved()}


def reference_of(task: dict, options: Options, say: Callable[[str], None]) -> dict[str, Any]:
    """{'reference_lap_s', 'builtin_ai_best_lap_s'} of the task, or {'note': why not}."""
    if not options.reference:
        return {"note": "not computed (--no-reference)"}
    from ..reference.summary import reference_times
    say("reference lap and built-in AI ...")
    try:
        return reference_times(task["scenario"], task["track"], task["car"], task["tyre"])
    except (ValueError, FileNotFoundError, KeyError) as exc:
        return {"note": f"not available: {exc}"}


def _reference_rows(ref: dict) -> list[tuple[str, Any]]:
    if "note" in ref:
        return [("reference lap / built-in AI", ref["note"])]
    return [("reference lap", _lap(ref.get("reference_lap_s"))),
            ("built-in AI (best of 4)", _lap(ref.get("builtin_ai_best_lap_s")))]


def _course_boards(store: Any, task: dict) -> list[Any]:
    boards = store.leaderboards(track=task["track"], car=task["car"], tyre=task["tyre"])
    return [b for b in boards if (b.scenario or None) == (task["scenario"] or None)]


def leaderboard_section(page: H.Page, task: dict, db: Any, ref: dict, mine: set[str] = frozenset()) -> Any:
    """The course's leaderboard from the lap store (this run's checkpoints marked); returns the best
    entry that has a stored trajectory's lap id (for the GIF), or None."""
    from ..analysis.lapstore import LapStore, default_db_path
    from .figures import leaderboard_png
    path = str(db or default_db_path())
    try:
        store = LapStore(path, create=False)
    except FileNotFoundError:
        page.add("Leaderboard", H.para(f"No lap store at {path} yet (laps are stored by pixelracer eval and "
                                       "pixelracer drive; --db FILE reads another)."))
        return None
    with store:
        boards = _course_boards(store, task)
        blocks = [H.para(f"From the lap store {path}: each driver's best valid lap on this course.", note=True)]
        best_with_traj = None
        for board in boards:
            rows, marked = [], []
            for i, e in enumerate(board.entries):
                name = e.driver_name + (f" [{e.checkpoint_sha256[:8]}]" if e.checkpoint_sha256 else "")
                if e.checkpoint_sha256 in mine:
                    marked.append(i)
                    name += "  (this run)"
                rows.append((e.rank or "-", name, e.driver_kind, _lap(e.best_lap_s),
                             "" if not e.gap_s else f"+{e.gap_s:.3f}", e.laps, e.valid_laps, e.date[:16].replace("T", " ")))
                if best_with_traj is None and e.best_lap_id is not None and store.trajectory(e.best_lap_id) is not None:
                    best_with_traj = (e, store.lap(e.best_lap_id), store.trajectory(e.best_lap_id))
            blocks.append(f"<h3>{H.esc(board.title)}</h3>")
            blocks.append(H.table(["rank", "driver", "kind", "best lap", "gap", "laps", "valid", "date (UTC)"], rows,
                                  numeric=(0, 3, 4, 5, 6), marked=marked))
            png = leaderboard_png(board.entries, ref.get("reference_lap_s"), ref.get("builtin_ai_best_lap_s"),
                                  mine=lambda e: e.checkpoint_sha256 in mine)
            if png:
                blocks.append(H.figure(png, "png", "best valid laps (a ring: this run's checkpoints), with the "
                                                   "reference lap and the built-in AI"))
        if not boards:
            blocks.append(H.para("No laps of this course in the store yet."))
    page.add("Leaderboard", *blocks)
    return best_with_traj


def figures_section(page: H.Page, folder: Path, title: str, skip: set[Path] = frozenset()) -> int:
    """Every figure in the folder tree (not tb/), each with its path as caption; returns how many."""
    found = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS)
        for name in sorted(files):
            p = Path(root) / name
            if p.suffix.lower() in FIGURE_SUFFIXES and p.resolve() not in skip:
                found.append(p)
    blocks, shown = [], 0
    for p in found[:MAX_FIGURES]:
        size = p.stat().st_size
        if size > MAX_FIGURE_BYTES:
            blocks.append(H.para(f"{p.relative_to(folder)}: {size / 1e6:.1f} MB, too large to embed", note=True))
            continue
        blocks.append(H.figure(p.read_bytes(), p.suffix.lower().lstrip("."), str(p.relative_to(folder))))
        shown += 1
    if len(found) > MAX_FIGURES:
        blocks.append(H.para(f"... and {len(found) - MAX_FIGURES} more figures in {folder}", note=True))
    if not found:
        other = "other " if skip else ""
        blocks.append(H.para(f"No {other}figures in this folder (pixelracer gradcam, perturb and eval --out write them "
                             "into a folder; put it inside the run's).", note=True))
    page.add(title, *blocks)
    return shown


def eval_block(ev: dict, where: str) -> str:
    """One eval.json as a table: laps, valid laps, the valid laps' statistics, vs the reference and AI."""
    stats = ev.get("stats") or {}
    summ = stats.get("summary") or {}
    rows = [("file", where), ("checkpoint", ev.get("checkpoint")), ("laps", ev.get("laps_completed")),
            ("valid laps", ev.get("valid_laps")), ("best valid lap", _lap(summ.get("min_s"))),
            ("mean / median", f"{_num(summ.get('mean_s'))} / {_num(summ.get('median_s'))} s"),
            ("std / IQR", f"{_num(summ.get('std_s'))} / {_num(summ.get('iqr_s'))} s"),
            ("how the run ended", ev.get("stop_reason"))]
    for key, name in (("reference", "reference lap"), ("builtin_ai", "built-in AI")):
        vs = (stats.get("vs") or {}).get(key)
        if vs:
            share = "-" if vs.get("share_faster") is None else f"{100 * vs['share_faster']:.0f} %"
            p = "-" if vs.get("p_value") is None else f"{vs['p_value']:.3g}"
            rows.append((f"vs {name} {_lap(vs.get('reference_s'))}",
                         f"{vs.get('faster', 0)} of {vs.get('n', 0)} faster ({share}); one-sided Wilcoxon p = {p}"
                         + (" (significant)" if vs.get("significant") else "")))
    times = ev.get("lap_times_s") or []
    valid = ev.get("valid") or []
    laps = ", ".join(f"{t:.3f}{'' if ok else '*'}" for t, ok in zip(times, valid)) or "none"
    rows.append(("laps (s; * invalid)", laps))
    return H.key_values(rows)


def _find(folder: Path, name: str) -> list[Path]:
    out = []
    for root, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS)
        if name in files:
            out.append(Path(root) / name)
    return out


def gif_section(page: H.Page, make: Callable[[], Any], options: Options, say: Callable[[str], None]) -> None:
    """The GIF of a lap: make() -> (LapFrames, track, condition), or a reason (str) why there is none."""
    from .figures import lap_gif
    if not options.gif:
        page.add("Best lap", H.para("No GIF (--no-gif).", note=True))
        return
    say("GIF of the lap ...")
    made = make()
    if isinstance(made, str):
        page.add("Best lap", H.para(made, note=True))
        return
    frames, track, condition = made
    data, facts = lap_gif(track, condition, frames, size=options.gif_size, seconds=options.gif_seconds)
    caption = (f"{frames.label}; {facts['frames']} frames at 10 a second, {facts['speedup']:.0f}x the lap's speed "
               f"(ego view and track map with the path, {facts['width']}x{facts['height']} px, {facts['bytes'] // 1000} KB)")
    page.add("Best lap", H.figure(data, "gif", caption, css_class="pixel"))


# ---------------------------------------------------------------------------------------------
# a run

def _run_checkpoint(folder: Path) -> Path | None:
    for name in ("best.pt", "last.pt"):
        if (folder / name).is_file():
            return folder / name
    return None


def _drive_checkpoint(path: Path) -> Any:
    """(LapFrames, track, condition) of a checkpoint's evaluation lap (the evaluations' protocol), or why not."""
    from ..env import RacingEnv
    from ..env.flying_lap import flying_lap_config
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    from ..train.evaluate import eval_protocol, track_length
    from .figures import frames_from_drive
    try:
        policy, ck = policy_from_checkpoint(str(path))
    except (ValueError, FileNotFoundError, KeyError) as exc:
        return f"No GIF: {exc}"
    env_cfg = env_config_from_checkpoint(ck)
    max_lap = float((ck.get("config") or {}).get("eval_max_lap_s") or 300.0)
    protocol = eval_protocol(1, max_lap)
    env = RacingEnv(flying_lap_config(env_cfg, protocol, track_length(env_cfg)))
    frames = frames_from_drive(env, policy.driver(deterministic=True), protocol)
    frames.label = f"{path.name} driving the evaluations' flying lap ({policy.weights} weights), {frames.label}"
    return frames, env.core.track, env_cfg.resolved()["condition"]


def _history_rows(history: list[dict], ref: dict) -> list[tuple]:
    rows = []
    for e in history:
        best = e.get("eval_best_valid_lap_s")
        times = ", ".join(f"{t:.2f}{'' if ok else '*'}" for t, ok in zip(e.get("eval_lap_times") or [],
                                                                         e.get("eval_valid") or [])) or "-"
        rows.append((e["epoch"], e.get("env_steps"), e.get("grad_steps"), _num(e.get("wall_s"), 0), times,
                     _lap(best), _gap(best, ref.get("reference_lap_s")), _gap(best, ref.get("builtin_ai_best_lap_s")),
                     _num(e.get("eval_progress_m"), 0), e.get("eval_stop") or ""))
    return rows


def _run_page(t: Target, db: Any, options: Options, say: Callable[[str], None]) -> H.Page:
    from ..analysis.curves import load_history
    from ..analysis.lapstore import file_sha256
    from .figures import training_curve_png
    folder = t.path
    config = _load_json(folder / "config.json") if (folder / "config.json").is_file() else {}
    history = load_history(folder) if (folder / "history.json").is_file() else []
    summary = _load_json(folder / "summary.json") if (folder / "summary.json").is_file() else {}
    if not config and not history:
        raise ValueError(f"{str(folder)!r} has neither config.json nor history.json")
    task = task_of(config) if config else {}
    ref = reference_of(task, options, say) if task else {"note": "the run's task is unknown (no config.json)"}
    page = H.Page(f"pixelracer run: {folder.resolve().name}", _subtitle(str(folder.resolve())))
    checkpoints = [p for p in (folder / "best.pt", folder / "last.pt") if p.is_file()]
    mine = {file_sha256(p) for p in checkpoints}
    bests = [(e.get("eval_best_valid_lap_s"), e["epoch"]) for e in history if e.get("eval_best_valid_lap_s") is not None]
    best = min(bests) if bests else None
    last = history[-1] if history else {}
    rows = [("task", ", ".join(f"{k} {v}" for k, v in task.items() if v)), ("agent", config.get("agent")),
            ("preset", config.get("preset")), ("epochs", len(history)), ("env steps", last.get("env_steps")),
            ("gradient steps", last.get("grad_steps")),
            ("wall-clock", f"{_num(summary.get('wall_s') or last.get('wall_s'), 0)} s"),
            ("best valid evaluation lap", f"{_lap(best[0])} (epoch {best[1]})" if best else "none yet"),
            *_reference_rows(ref)]
    if best and "note" not in ref:
        rows += [("gap to the reference lap", _gap(best[0], ref.get("reference_lap_s"))),
                 ("gap to the built-in AI", _gap(best[0], ref.get("builtin_ai_best_lap_s")))]
    rows.append(("checkpoints", ", ".join(f"{p.name} [{file_sha256(p)[:8]}]" for p in checkpoints) or "none"))
    page.add("Summary", H.key_values(rows))
    if config:
        page.add("Configuration", H.details(f"config.json: the {len(config)} settings the run was trained with "
                                            "(resolved; '-' is the preset's default)", H.key_values(sorted(config.items()))))
    if history:
        say("training curves ...")
        png = training_curve_png(history, ref.get("reference_lap_s"), ref.get("builtin_ai_best_lap_s"))
        page.add("Training curves", H.figure(png, "png", "history.json: each epoch's evaluation laps"),
                 H.table(["epoch", "env steps", "grad steps", "wall (s)", "laps (s; * invalid)", "best valid",
                          "vs reference", "vs built-in AI", "metres", "ended"], _history_rows(history, ref),
                         numeric=(0, 1, 2, 3, 8)))
    shown = _evaluation_section(page, folder, history, ref)
    if task:
        leaderboard_section(page, task, db, ref, mine)
    else:
        page.add("Leaderboard", H.para("The run's task is unknown (no config.json).", note=True))
    ck = _run_checkpoint(folder)
    gif_section(page, (lambda: _drive_checkpoint(ck)) if ck else (lambda: "No checkpoint (best.pt, last.pt) to drive."),
                options, say)
    figures_section(page, folder, "Analysis figures", skip=shown)
    return page


def _evaluation_section(page: H.Page, folder: Path, history: list[dict], ref: dict) -> set[Path]:
    """eval.json files of the folder (with their laps.png), else the last epoch's evaluation."""
    evals = _find(folder, "eval.json")
    shown: set[Path] = set()
    blocks = []
    for p in evals:
        blocks.append(eval_block(_load_json(p), str(p.relative_to(folder))))
        png = p.parent / "laps.png"
        if png.is_file():
            blocks.append(H.figure(png.read_bytes(), "png", f"{png.relative_to(folder)}: the laps' distribution"))
            shown.add(png.resolve())
    if not evals:
        last = history[-1] if history else {}
        blocks.append(H.para("No eval.json in the folder (pixelracer eval --checkpoint RUN/best.pt --out RUN/eval "
                             "writes one); the last epoch's evaluation instead.", note=True))
        blocks.append(H.key_values([("epoch", last.get("epoch")),
                                    ("laps (s; * invalid)", ", ".join(f"{t:.3f}{'' if ok else '*'}" for t, ok in zip(
                                        last.get("eval_lap_times") or [], last.get("eval_valid") or [])) or "none"),
                                    ("best valid lap", _lap(last.get("eval_best_valid_lap_s"))),
                                    *_reference_rows(ref)]))
    page.add("Evaluation laps", *blocks)
    return shown


# ---------------------------------------------------------------------------------------------
# a study

def _study_task(folder: Path) -> dict | None:
    for name in ["eval.json", "gradcam.json", *sorted(p.name for p in folder.glob("perturb_*.json"))]:
        p = folder / name
        if p.is_file():
            d = _load_json(p)
            task = d.get("task") or (d.get("tasks") or [None])[0]
            if isinstance(task, dict):
                return task_of(task)
    return None


def _perturb_block(d: dict, name: str) -> str:
    rows = [(r.get("label"), r.get("laps_completed"), r.get("laps_attempted"),
             "-" if r.get("completion_share") is None else f"{100 * r['completion_share']:.0f} %",
             _num(r.get("course_coverage_mean"), 2), _num(r.get("lap_time_mean_s")), r.get("valid_laps"))
            for r in d.get("levels") or []]
    return (f"<h3>{H.esc(name)}: {H.esc(d.get('kind'))}</h3>"
            + H.table(["level", "laps completed", "attempted", "completion", "coverage (laps)", "mean lap (s)", "valid"],
                      rows, numeric=(1, 2, 3, 4, 5, 6)))


def _gradcam_block(d: dict, name: str) -> str:
    strips = d.get("strips") or []
    return (f"<h3>{H.esc(name)}</h3>"
            + H.key_values([("checkpoint", d.get("checkpoint")), ("layer", d.get("layer")),
                            ("explain", d.get("explain")), ("strips", len(strips) if isinstance(strips, list) else strips)]))


def _study_page(t: Target, db: Any, options: Options, say: Callable[[str], None]) -> H.Page:
    folder = t.path
    task = _study_task(folder)
    ref = reference_of(task, options, say) if task else {"note": "the study's task is unknown"}
    page = H.Page(f"pixelracer study: {folder.resolve().name}", _subtitle(str(folder.resolve())))
    page.add("Summary", H.key_values([("task", ", ".join(f"{k} {v}" for k, v in (task or {}).items() if v) or "unknown"),
                                      *_reference_rows(ref)]))
    shown: set[Path] = set()
    for p in _find(folder, "eval.json"):
        blocks = [eval_block(_load_json(p), str(p.relative_to(folder)))]
        png = p.parent / "laps.png"
        if png.is_file():
            blocks.append(H.figure(png.read_bytes(), "png", f"{png.relative_to(folder)}"))
            shown.add(png.resolve())
        page.add("Evaluation laps", *blocks)
    for p in sorted(folder.glob("perturb_*.json")):
        blocks = [_perturb_block(_load_json(p), p.name)]
        png = p.with_suffix(".png")
        if png.is_file():
            blocks.append(H.figure(png.read_bytes(), "png", png.name))
            shown.add(png.resolve())
        page.add("Perturbation study", *blocks)
    if (folder / "gradcam.json").is_file():
        page.add("Guided Grad-CAM", _gradcam_block(_load_json(folder / "gradcam.json"), "gradcam.json"))
    best = leaderboard_section(page, task, db, ref) if task else None
    if task:
        gif_section(page, lambda: _course_lap(best, task), options, say)
    figures_section(page, folder, "Figures", skip=shown)
    return page


def _course_lap(best: Any, task: dict) -> Any:
    """(LapFrames, track, condition) of the best stored lap with a trajectory, else of the built-in AI's lap."""
    from ..sim import load_track
    from .figures import frames_from_trajectory
    if best is not None:
        entry, lap, traj = best
        track = load_track(lap.track)
        label = (f"the best stored lap with a trajectory: {entry.driver_name} ({entry.driver_kind}), "
                 f"{_lap(lap.lap_time_s)}, {'valid' if lap.valid else 'invalid'}, stored {lap.recorded_at[:10]}")
        frames = frames_from_trajectory(track, traj, label, lap.lap_time_s, lap.valid)
        return frames, track, lap.condition or task["condition"]
    return _builtin_lap(task)


def _builtin_lap(task: dict) -> Any:
    """(LapFrames, track, condition) of the built-in AI's flying lap (no stored lap has a trajectory)."""
    from ..reference import builtin_driver, builtin_env, driver_config_for
    from ..reference.summary import task_reference
    from .figures import frames_from_drive
    ref = task_reference(task["scenario"], task["track"], task["car"], task["tyre"])
    protocol = ref.protocol(laps=1)
    env = builtin_env(ref, protocol, condition=task["condition"])
    driver = builtin_driver(ref, driver_config_for(task["scenario"]), env.proprio_names)
    frames = frames_from_drive(env, driver, protocol)
    frames.label = "no stored lap with a trajectory: the built-in AI's flying lap, " + frames.label
    return frames, ref.track, task["condition"]


# ---------------------------------------------------------------------------------------------
# a scenario

def _scenario_page(t: Target, db: Any, options: Options, say: Callable[[str], None]) -> H.Page:
    from .figures import reference_png
    task = task_of({"scenario": t.scenario})
    ref = reference_of(task, options, say)
    page = H.Page(f"pixelracer scenario: {t.scenario}", _subtitle(f"scenario {t.scenario}"))
    page.add("Summary", H.key_values([("track", task["track"]), ("car", task["car"]), ("tyre", task["tyre"]),
                                      ("condition", task["condition"]), *_reference_rows(ref)]))
    if options.reference:
        from ..reference.summary import task_reference
        say("reference figure ...")
        page.add("Reference lap", H.figure(reference_png(task_reference(t.scenario)), "png",
                                           "the reference lap: minimum-curvature line coloured by the speed profile"))
    best = leaderboard_section(page, task, db, ref)
    gif_section(page, lambda: _course_lap(best, task), options, say)
    return page
