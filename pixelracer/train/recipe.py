"""The teacher-student recipes in one call: a privileged teacher first, then the vision student.

    pixelracer train --recipe teacher-student-v2 --agent vision --out runs/monza_ts
    pixelracer train --recipe teacher-student --agent vision --hours 3 --out runs/monza_ts

train the privileged agent (course points in its policy, no images: cheap) into OUT/teacher with
the recipe's settings, then the student (the agent asked for) into OUT/student with the teacher's
checkpoint as `--teacher`: the teacher's critics start the student's, the teacher drives the
warm-up, and its actions on every sampled state are distilled into the student's actor while
QR-SAC takes over (docs/training.md, 'Recipes'). `teacher-student` splits `--hours` (the teacher
gets `--teacher-hours`, default half, and the student is taught by its last.pt); `teacher-student-v2`
budgets both stages in gradient steps (the teacher `--teacher-epochs`, 173 by default, the student
`--epochs`, 11) and the student is taught by the teacher's best epoch (best.pt). Each stage resumes
where it stopped when the command is run again.
"""
from __future__ import annotations

import os
import sys

from .config import TWO_STAGE_RECIPES, V2_TEACHER_DEFAULTS, TrainConfig, with_recipe

STUDENT_ONLY = ("teacher", "extra_teacher", "distil_weight", "distil_weight_final", "distil_anneal_steps", "image", "steer_noise",
                "steer_noise_rho", "steer_noise_share")
TEACHER_ONLY = ("actor_course_noise_lat", "actor_course_noise_long", "actor_course_noise_yaw")   # both recipes
# teacher-student-v2's two-stage run: these options go to one stage only (the others to both)
V2_STUDENT_ONLY = STUDENT_ONLY + ("epochs", "keep_policies_every", "select_laps", "select_from_step")
V2_TEACHER_ONLY = ("teacher_epochs", "teachers", "line_start_share", "std_min", "pedal_noise", "pedal_noise_rho",
                   "pedal_noise_share", "pedal_noise_until_step", "pedal_noise_late_from_step",
                   "pedal_noise_late_share", "lr_final", "lr_decay_start", "lr_decay_start_step", "lr_decay_end_step",
                   *TEACHER_ONLY)


def needs_teacher_stage(given: dict) -> bool:
    """Whether these options ask for the two-stage run (a teacher-student recipe, an image agent, no --teacher)."""
    return (given.get("recipe", TrainConfig.recipe) in TWO_STAGE_RECIPES
            and given.get("agent", TrainConfig.agent) != "privileged" and not given.get("teacher"))


def teacher_checkpoint(teacher_dir: str, recipe: str) -> str:
    """The teacher stage's checkpoint that teaches the student: its best epoch for teacher-student-v2
    (its last.pt if no epoch drove a valid lap), its last.pt for teacher-student."""
    best = os.path.join(teacher_dir, "best.pt")
    if recipe == "teacher-student-v2" and os.path.isfile(best):
        return best
    return os.path.join(teacher_dir, "last.pt")


def check_teachers_option(given: dict) -> None:
    """--teachers 2 trains two teachers of a two-stage teacher-student-v2 run; anywhere else it would do nothing."""
    if given.get("teachers", 1) == 1:
        return
    if given.get("recipe") != "teacher-student-v2" or not needs_teacher_stage(given):
        raise ValueError(f"--teachers {given['teachers']} trains the teachers of a two-stage run: it needs --recipe "
                         f"teacher-student-v2, an image agent (--agent vision) and no --teacher (with --teacher, "
                         f"give the second one as --extra-teacher)")


def stage_configs(given: dict) -> tuple[TrainConfig, TrainConfig]:
    """(teacher, student) configs of a two-stage run from the options `given` (with --teachers 2 the first
    teacher's; `teacher_stage_configs` gives both)."""
    check_teachers_option(given)
    if given.get("recipe") == "teacher-student-v2":       # its teacher-only options need the teacher's defaults
        return _v2_stage_configs(given, with_recipe({k: v for k, v in given.items() if k not in V2_TEACHER_ONLY}))
    full = with_recipe(given)
    if full.hours <= 0:
        raise ValueError("the two-stage teacher-student run needs a wall-clock budget (--hours) to split, "
                         "or train the teacher yourself and pass --teacher CHECKPOINT")
    teacher_h = full.teacher_hours or full.hours / 2.0
    if teacher_h >= full.hours:
        raise ValueError(f"--teacher-hours {teacher_h} leaves nothing of --hours {full.hours} for the student")
    teacher_dir, student_dir = os.path.join(full.out, "teacher"), os.path.join(full.out, "student")
    teacher_given = {k: v for k, v in given.items() if k not in STUDENT_ONLY and k != "resume"}
    teacher_given.update(agent="privileged", out=teacher_dir, hours=teacher_h, lr_decay_start=0.0, lr_final=1.0,
                         lr_decay_start_step=None, lr_decay_end_step=None)
    student_given = {k: v for k, v in given.items() if k not in TEACHER_ONLY + ("resume",)}
    student_given.update(out=student_dir, hours=full.hours - teacher_h, teacher=os.path.join(teacher_dir, "last.pt"))
    if "lr_decay_start" in given:
        student_given["lr_decay_start"] = max(0.0, given["lr_decay_start"] - teacher_h)
    return with_recipe(teacher_given), with_recipe(student_given)


def _v2_stage_configs(given: dict, full: TrainConfig) -> tuple[TrainConfig, TrainConfig]:
    if full.hours > 0 or given.get("teacher_hours"):
        raise ValueError("--recipe teacher-student-v2 budgets its stages in gradient steps (--teacher-epochs for "
                         "the teacher, --epochs for the student), the same on every machine; --hours and "
                         "--teacher-hours split a wall-clock budget with --recipe teacher-student")
    teacher_dir, student_dir = os.path.join(full.out, "teacher"), os.path.join(full.out, "student")
    teacher_given = {k: v for k, v in given.items() if k not in V2_STUDENT_ONLY + ("resume", "teacher_epochs")}
    teacher_given.update(agent="privileged", out=teacher_dir)
    if given.get("teacher_epochs"):
        teacher_given["epochs"] = given["teacher_epochs"]
    teacher_given.update(_scaled_step_switches(teacher_given))
    student_given = {k: v for k, v in given.items() if k not in V2_TEACHER_ONLY + ("resume",)}
    student_given.update(out=student_dir, teacher=os.path.join(teacher_dir, "best.pt"))
    return with_recipe(teacher_given), with_recipe(student_given)


V2_STEP_SWITCHES = ("pedal_noise_until_step", "pedal_noise_late_from_step", "lr_decay_start_step")


def _scaled_step_switches(teacher_given: dict) -> dict:
    """The v2 teacher's schedule switches not given, moved in proportion to its budget in gradient steps
    when that is not the recipe's 173,000 (--teacher-epochs, --grad-steps-per-epoch)."""
    recipe_steps = V2_TEACHER_DEFAULTS["epochs"] * 1000
    epochs = teacher_given.get("epochs", V2_TEACHER_DEFAULTS["epochs"])
    per_epoch = TrainConfig(preset=teacher_given.get("preset", TrainConfig.preset),
                            grad_steps_per_epoch=teacher_given.get("grad_steps_per_epoch")).epoch_steps
    if epochs * per_epoch == recipe_steps:
        return {}
    scale = epochs * per_epoch / recipe_steps
    return {k: int(round(V2_TEACHER_DEFAULTS[k] * scale)) for k in V2_STEP_SWITCHES if k not in teacher_given}


def teacher_stage_configs(given: dict) -> list[TrainConfig]:
    """The teacher stage's configs: one, or with --teachers 2 a second of seed S+1 into OUT/teacher_2, the
    threads split between the two (each trains in a process of its own)."""
    teacher_cfg, _ = stage_configs(given)
    if teacher_cfg.teachers == 1:
        return [teacher_cfg]
    threads = max(1, teacher_cfg.torch_threads() // 2)
    first = teacher_cfg.replace(threads=threads, teachers=1)
    second = first.replace(seed=first.seed + 1, out=os.path.join(os.path.dirname(first.out), "teacher_2"))
    return [first, second]


TEACHER_CHOICE = "teacher_choice.json"


def chosen_teacher(teacher_cfgs: list[TrainConfig], student_cfg: TrainConfig) -> str:
    """The checkpoint that teaches the student: the one teacher's (`teacher_checkpoint`), or with two the
    faster on ten flying laps (`pixelracer select`'s ranking of their checkpoints: every lap valid first, then
    by the mean lap), written once to OUT/teacher_choice.json and read back on a rerun."""
    paths = [teacher_checkpoint(c.out, student_cfg.recipe) for c in teacher_cfgs]
    if len(paths) == 1:
        return paths[0]
    import json
    from ..analysis.checkpoint_eval import atomic_write_json
    from ..analysis.select import select_policy
    done = os.path.join(os.path.dirname(teacher_cfgs[0].out), TEACHER_CHOICE)
    if os.path.isfile(done):
        with open(done) as f:
            saved = json.load(f)
        if sorted(r["checkpoint"] for r in saved["rows"]) == sorted(paths):
            return saved["rows"][0]["checkpoint"]
    laps = student_cfg.select_laps or 10
    print(f"choosing the student's teacher: {len(paths)} teachers on {laps} laps each", file=sys.stderr, flush=True)
    result = select_policy(paths, laps, max_lap_s=student_cfg.eval_max_lap_s)
    atomic_write_json(result, done)
    for r in result["rows"]:
        mean = r["mean_valid_lap_s"]
        print(f"  {r['checkpoint']}: {r['valid_laps']}/{laps} valid, mean "
              f"{'-' if mean is None else f'{mean:.3f}'} s", file=sys.stderr, flush=True)
    return result["rows"][0]["checkpoint"]


def _pending(cfg: TrainConfig) -> TrainConfig | None:
    """The stage's config to run (new or resumed), or None when it has finished."""
    state = _stage_state(cfg.out)
    if state == "done":
        if not _summary(cfg.out).get("interrupted"):
            return None
        state = "resume"
    return cfg.replace(resume=state == "resume")


def _summary(out: str) -> dict:
    import json
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def _train_in_child(cfg_dict: dict, log_path: str) -> None:
    """A teacher in a process of its own (`--teachers 2`), its output into `log_path`."""
    from .loop import train
    with open(log_path, "a", buffering=1) as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        sys.stdout = sys.stderr = log
        train(TrainConfig.from_dict(cfg_dict))


def _train_teachers(cfgs: list[TrainConfig]) -> list[dict]:
    """Train the teachers (the first here, a second side by side in a child process) and return their summaries.
    A stop (Ctrl-C, SIGTERM) of this process stops both, each with its checkpoint."""
    import multiprocessing
    import signal
    from .loop import train
    pending = [_pending(c) for c in cfgs]
    child = None
    if len(cfgs) > 1 and pending[1] is not None:
        log_path = pending[1].out.rstrip("/") + ".log"
        child = multiprocessing.get_context("spawn").Process(target=_train_in_child, args=(pending[1].to_dict(), log_path),
                                                             name="pixelracer-teacher-2")
        child.start()
        print(f"teacher 2 (seed {pending[1].seed}) trains side by side in process {child.pid}; its output: {log_path}",
              file=sys.stderr, flush=True)
    try:
        first = train(pending[0]) if pending[0] is not None else _summary(cfgs[0].out)
        if child is not None and first.get("interrupted"):
            os.kill(child.pid, signal.SIGTERM)
        if child is not None:
            child.join()
    except KeyboardInterrupt:
        if child is not None:
            os.kill(child.pid, signal.SIGTERM)
            child.join()
        raise
    summaries = [first]
    for c in cfgs[1:]:
        if not os.path.isfile(os.path.join(c.out, "summary.json")):
            raise RuntimeError(f"the second teacher stopped without a summary (exit code "
                               f"{child.exitcode if child else '?'}): see {c.out.rstrip('/')}.log; run the command "
                               f"again to resume it")
        summaries.append(_summary(c.out))
    return summaries


def recipe_path(given: dict) -> str:
    """OUT/recipe.json: the options of a two-stage run (what `--resume` continues)."""
    return os.path.join(given.get("out", TrainConfig.out), "recipe.json")


def _stage_state(out: str) -> str:
    if os.path.isfile(os.path.join(out, "summary.json")):
        return "done"
    return "resume" if os.path.isfile(os.path.join(out, "last.pt")) else "new"


def train_teacher_student(given: dict) -> dict:
    """Run (or continue) both stages; returns {'teacher': summary, ['teacher_2': summary,] 'student': summary}."""
    from .checkpoint import atomic_json
    from .loop import train
    teacher_cfgs = teacher_stage_configs(given)           # validates both stages before anything is written
    student_cfg = stage_configs(given)[1]
    os.makedirs(os.path.dirname(recipe_path(given)) or ".", exist_ok=True)   # not with_recipe(given): the
    # options of one stage only (a v2 teacher's --lr-decay-start-step) need that stage's defaults
    atomic_json({k: v for k, v in given.items() if k != "resume"}, recipe_path(given))
    names = ["teacher"] + [f"teacher_{i + 1}" for i in range(1, len(teacher_cfgs))]
    summaries = dict(zip(names, _train_teachers(teacher_cfgs)))
    if any(s.get("interrupted") for s in summaries.values()):
        return summaries
    # the teacher's best epoch exists only once it has trained
    cfg = student_cfg.replace(teacher=chosen_teacher(teacher_cfgs, student_cfg))
    pending = _pending(cfg)
    summaries["student"] = train(pending) if pending is not None else _summary(cfg.out)
    return summaries
