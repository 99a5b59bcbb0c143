"""The teacher-student recipe in one call: a privileged teacher first, then the vision student.

    pixelracer train --recipe teacher-student --agent vision --hours 3 --out runs/monza_ts

trains the privileged agent (course points in its policy, no images: cheap) for `--teacher-hours`
(default half of `--hours`) into OUT/teacher with the recipe's settings, then the student (the
agent asked for) for the rest of the budget into OUT/student with `--teacher OUT/teacher/last.pt`:
the teacher's critics start the student's, the teacher drives the warm-up, and its actions on
every sampled state are distilled into the student's actor while QR-SAC takes over
(docs/training.md, 'Recipes'). Each stage resumes where it stopped when the command is run again.
"""
from __future__ import annotations

import os

from .config import TrainConfig, with_recipe

STUDENT_ONLY = ("teacher", "distil_weight", "distil_weight_final", "distil_anneal_steps", "image")


def needs_teacher_stage(given: dict) -> bool:
    """Whether these options ask for the two-stage run (the recipe, an image agent, no --teacher)."""
    cfg = with_recipe(given)
    return cfg.recipe == "teacher-student" and cfg.agent != "privileged" and not cfg.teacher


def stage_configs(given: dict) -> tuple[TrainConfig, TrainConfig]:
    """(teacher, student) configs of a two-stage run from the options `given`."""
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
                         lr_decay_start_step=None)
    student_given = {k: v for k, v in given.items() if k != "resume"}
    student_given.update(out=student_dir, hours=full.hours - teacher_h, teacher=os.path.join(teacher_dir, "last.pt"))
    if "lr_decay_start" in given:
        student_given["lr_decay_start"] = max(0.0, given["lr_decay_start"] - teacher_h)
    return with_recipe(teacher_given), with_recipe(student_given)


def recipe_path(given: dict) -> str:
    """OUT/recipe.json: the options of a two-stage run (what `--resume` continues)."""
    return os.path.join(given.get("out", TrainConfig.out), "recipe.json")


def _stage_state(out: str) -> str:
    if os.path.isfile(os.path.join(out, "summary.json")):
        return "done"
    return "resume" if os.path.isfile(os.path.join(out, "last.pt")) else "new"


def train_teacher_student(given: dict) -> dict:
    """Run (or continue) both stages; returns {'teacher': summary, 'student': summary}."""
    from .checkpoint import atomic_json
    from .loop import train
    teacher_cfg, student_cfg = stage_configs(given)        # validates both before anything is written
    os.makedirs(with_recipe(given).out, exist_ok=True)
    atomic_json({k: v for k, v in given.items() if k != "resume"}, recipe_path(given))
    summaries = {}
    for name, cfg in (("teacher", teacher_cfg), ("student", student_cfg)):
        state = _stage_state(cfg.out)
        if state == "done":
            import json
            with open(os.path.join(cfg.out, "summary.json")) as f:
                summaries[name] = json.load(f)
            if not summaries[name].get("interrupted"):
                continue
            state = "resume"
        summaries[name] = train(cfg.replace(resume=state == "resume"))
        if summaries[name].get("interrupted"):
            break
    return summaries
