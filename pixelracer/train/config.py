"""Training configuration: one frozen dataclass; the `pixelracer train` options are derived from it.

Every field is an option (`--field-name`); `help` comes from the field's metadata. The resolved
config (with the agent's hyperparameters filled in) is saved as `config.json` in the run folder.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
from dataclasses import dataclass, field, fields

from ..agent.config import ACTOR_Q, AI_LABEL_ACTIONS, DISTRIBUTIONS, PRESETS, TARGET_Q, VARIANTS, AgentConfig, check_choice


WARMUP_DRIVERS = ("random", "builtin", "teacher")
RECIPES = ("paper", "teacher-student", "teacher-student-v2")
TWO_STAGE_RECIPES = ("teacher-student", "teacher-student-v2")

# What `--recipe` sets where the command line does not (docs/training.md, 'Recipes'). `paper` is the
# dataclass's defaults; `teacher-student` is issue 14's CPU recipe (benchmarks/teacher_student/), and
# `teacher-student-v2` the same with the options and step budgets of the shipped Monza policies.
_TS_BASE = {"num_envs": 64, "utd": 0.05, "warmup_steps": 40000, "warmup_driver": "builtin"}
RECIPE_DEFAULTS: dict[str, dict] = {
    "paper": {},
    "teacher-student": dict(_TS_BASE),
    "teacher-student-v2": dict(_TS_BASE),
}
# teacher-student-v2, for a privileged agent without --teacher (the teacher): the options of the run behind
# policies/teachers/monza_pn25_teacher.pt (benchmarks/teacher_student/README.md, sessions 20-23): starts on
# the reference lap at 50-100 % of its speed, a low floor of the policy's scale, AR(1) pedal noise on every
# car until step 80,000 and on a quarter of them from step 100,000, a price on tyres off the track, and
# the learning rates falling to 0.1x over the last 51,500 of 173,000 gradient steps
V2_TEACHER_DEFAULTS = {
    "line_start_share": 0.8, "env_options": '{"line_start_speed_min": 0.5}', "std_min": 0.02,
    "pedal_noise": 0.2, "pedal_noise_rho": 0.95, "pedal_noise_until_step": 80000,
    "pedal_noise_late_from_step": 100000, "pedal_noise_late_share": 0.25, "w_tyres_off": 1.0,
    "epochs": 173, "lr_final": 0.1, "lr_decay_start_step": 121500,
}
# ... and for a student (an agent with --teacher): 11,000 steps keeping its policy every 1,000, of which
# `pixelracer train` picks the fastest with every lap valid on 10 laps from step 5,000 on (OUT/selected.pt)
V2_STUDENT_DEFAULTS = {"w_tyres_off": 1.0, "epochs": 11, "replay_gb": 3.0, "keep_policies_every": 1000,
                       "select_laps": 10, "select_from_step": 5000}
# ... and for a student (an image agent with --teacher): the teacher drives the warm-up, its critics
# start the student's, and its actions are distilled into the student's actor
# (and a quarter of each batch from the teacher's warm-up, cloned for the first 20,000 steps)
STUDENT_DEFAULTS = {"warmup_driver": "teacher", "distil_weight": 1.0, "distil_weight_final": 0.1,
                    "distil_anneal_steps": 60000, "demo_share": 0.25, "demo_bc_weight": 1.0, "demo_bc_steps": 20000}


def _f(default, help: str, **kw):
    return field(default=default, metadata={"help": help, **kw})


@dataclass(frozen=True)
class TrainConfig:
    # task
    scenario: str | None = _f("monza", "scenario (monza, tokyo, spa); track/car/tyre/condition override it")
    track: str | None = _f(None, "track instead of the scenario's")
    car: str | None = _f(None, "car instead of the scenario's")
    tyre: str | None = _f(None, "tyre compound instead of the scenario's")
    condition: str | None = _f(None, "visual condition instead of the scenario's")
    w_off_course: float = _f(10.0, "reward weight of the off-course penalty, per second with three tyres off x "
                                   "speed (the paper's 10)")
    w_off_course_late: float | None = _f(None, "from --w-off-course-late-from hours on, the collection's off-course "
                                               "weight (transitions already in the replay keep theirs; default: "
                                               "none, --w-off-course throughout)")
    w_off_course_late_from: float = _f(0.0, "hours of training after which --w-off-course-late applies")
    w_off_course_late_from_step: int | None = _f(None, "instead of --w-off-course-late-from: the gradient step from "
                                                       "which --w-off-course-late applies (the same switch on every "
                                                       "machine)")
    w_wall: float = _f(10.0, "reward weight of the wall-contact penalty (the paper's 10)")
    wall_margin: float = _f(0.0, "metres: the wall penalty also counts steps that end with the body closer "
                                 "than this to a wall (a safety band against grazing; default 0, the paper's "
                                 "contact only; docs/env.md, 'Reward')")
    w_tyres_off: float = _f(0.0, "reward weight of the tyres-off price (ours, not the paper's): per second x speed x "
                                 "the share of the four tyres beyond the curbs at a step's end; the off-course "
                                 "penalty counts three tyres or more only (default 0; docs/env.md, 'Tyres off')")
    edge_margin: float = _f(0.0, "metres: the tyres-off price also counts tyres closer than this to the outer edge "
                                 "of the curbs (a safety band at the track limits; needs --w-tyres-off > 0; "
                                 "default 0: tyres beyond the curbs only; docs/env.md, 'Tyres off')")
    edge_price: str = _f("flat", "how the tyres-off price counts --edge-margin's band: flat (a tyre in the band "
                                 "costs what a tyre off costs) or rising (a tyre in the band one unit, a tyre off "
                                 "two; docs/env.md, 'Edge margin')", choices=("flat", "rising"))
    line_start_share: float | None = _f(None, "share of the random resets that start on the reference lap at 85-100 %% "
                                              "of its speed (the 85 is --env-options "
                                              "'{\"line_start_speed_min\": F}'), for a 20 s episode (default 0: "
                                              "the paper's starts only; docs/env.md, 'Line starts')")
    env_options: str | None = _f(None, "JSON object of further EnvConfig fields for the training env, e.g. "
                                       "'{\"grayscale\": true, \"image_size\": 32}' (the ablation studies' "
                                       "conditions; docs/env.md lists the fields)")
    # agent
    agent: str = _f("vision", "agent variant: vision | symmetric | privileged", choices=VARIANTS)
    preset: str = _f("compact", "network preset: paper | compact", choices=PRESETS)
    distribution: str = _f("truncated", "policy distribution: truncated (paper) | tanh", choices=DISTRIBUTIONS)
    batch_size: int | None = _f(None, "batch size (default: the preset's, 512 paper / 256 compact)")
    actor_lr: float | None = _f(None, "actor learning rate (default: the preset's)")
    critic_lr: float | None = _f(None, "critic learning rate (default: the preset's)")
    std_min: float | None = _f(None, "lower bound of the policy's scale (default: the preset's)")
    actor_avg_tau: float | None = _f(None, "rate of the averaged actor that evaluations drive, 0: evaluate the "
                                           "current actor (default: the preset's, 0 paper / 0.001 compact)")
    actor_course_noise_lat: float | None = _f(None, "privileged agent: std (m) of a lateral error in the car's position from "
                                              "which its actor's updates see the course points (the critics see the exact "
                                              "ones), so a teacher keeps the margins its vision student needs (default 0: none)")
    actor_course_noise_long: float | None = _f(None, "std (m) of that error along the car (default 0)")
    actor_course_noise_yaw: float | None = _f(None, "std (degrees) of that error's heading (default 0)")
    critic_hidden: str | None = _f(None, "the critics' hidden layer widths, comma-separated, e.g. 512,512,512 "
                                         "(default: the preset's, 256,256 compact; a student's must match its "
                                         "teacher's)")
    critic_layer_norm: bool | None = _f(None, "LayerNorm in the critics' hidden layers (default: off; a student's "
                                              "must match its teacher's)")
    distil_weight: float | None = _f(None, "weight of the distillation of --teacher's actions into the actor, in units "
                                           "of mean|Q| (default 0; 1 for a teacher-student student)")
    distil_weight_final: float | None = _f(None, "the distillation weight falls linearly to this (default 0; 0.1 "
                                                 "for a student)")
    distil_anneal_steps: int | None = _f(None, "gradient steps of that fall (default 0: constant; 60000 for a student)")
    demo_bc_weight: float | None = _f(None, "behaviour cloning of the --demo-share demonstrations in each batch, in "
                                            "units of mean|Q| (default 0)")
    demo_bc_steps: int | None = _f(None, "the cloning weight falls linearly to 0 over this many gradient steps "
                                         "(default 0: constant)")
    aux_course_weight: float | None = _f(None, "an auxiliary head on the image actor's features predicts the course "
                                               "points the critic sees, with this weight in units of mean|Q|: the "
                                               "encoder learns the road ahead (default 0: none; docs/agent.md, "
                                               "'Auxiliary course head')")
    ai_label_weight: float | None = _f(None, "DAgger with the built-in AI: every state the collection visits is "
                                             "labelled with the AI's action there and the actor is pulled toward "
                                             "it with this weight, in units of mean|Q| (default 0: none)")
    ai_label_weight_final: float | None = _f(None, "the AI-label weight falls linearly to this (default 0)")
    ai_label_steps: int | None = _f(None, "gradient steps of that fall (default 0: the weight stays constant)")
    ai_label_action: str | None = _f(None, "which part of the action the AI labels pull: both (the default), steer "
                                           "(the AI's line; the pedal left to QR-SAC) or pedal",
                                     choices=tuple(AI_LABEL_ACTIONS))
    pedal_noise: float | None = _f(None, "std of an extra AR(1) Gaussian noise on the pedal of collected actions "
                                         "(sustained throttle/brake deviations; default 0: none)")
    pedal_noise_rho: float | None = _f(None, "its step-to-step correlation (default 0.9)")
    pedal_noise_share: float | None = _f(None, "the share of the cars whose pedal gets that noise (default 1: all); "
                                               "the others' n-step returns stay free of it")
    pedal_noise_until_step: int | None = _f(None, "the gradient step from which the collection adds no more pedal "
                                                  "noise (transitions already in the replay keep theirs; default: "
                                                  "none, the noise throughout)")
    pedal_noise_late_from_step: int | None = _f(None, "the gradient step from which the pedal noise (--pedal-noise) is "
                                                      "on again, after --pedal-noise-until-step stopped it, on "
                                                      "--pedal-noise-late-share of the cars (default: none)")
    pedal_noise_late_share: float | None = _f(None, "the share of the cars with pedal noise from "
                                                    "--pedal-noise-late-from-step on (the first cars, as "
                                                    "--pedal-noise-share)")
    steer_noise: float | None = _f(None, "std of an extra AR(1) Gaussian noise on the steering of collected actions "
                                         "(sustained excursions from the policy's line, which a student's teacher "
                                         "labels the way back from; default 0: none)")
    steer_noise_rho: float | None = _f(None, "its step-to-step correlation (default 0.9)")
    steer_noise_share: float | None = _f(None, "the share of the cars whose steering gets that noise: the last "
                                               "round(share x cars) (default 1: all)")
    throttle_probe_rate: float | None = _f(None, "throttle probes: per control step, the chance that a probe car starts "
                                                 "holding full throttle (the policy still steers) for 1 to "
                                                 "--throttle-probe-steps steps (default 0: none)")
    throttle_probe_steps: int | None = _f(None, "the longest throttle probe, in control steps (default 30: 3 s)")
    throttle_probe_share: float | None = _f(None, "the share of the cars that probe: the last round(share x cars) "
                                                  "(default 1: all)")
    gamma: float | None = _f(None, "the discount per control step (default 0.9896, the paper's: a horizon of about "
                                   "9.6 s at 10 Hz; lower values weigh the next seconds more and carry less of the "
                                   "critics' own estimate through the bootstrap)")
    n_step: int | None = _f(None, "the critics' n-step returns: rewards summed over this many control steps before "
                                  "the bootstrap (default 7, the paper's; longer windows lean less on the "
                                  "critics' own estimate of states the replay rarely holds)")
    actor_q: str | None = _f(None, "how the actor's loss combines the twin critics: min (SAC's and the paper's, "
                                   "the default) or mean (less pessimism where the critics disagree)",
                             choices=ACTOR_Q)
    target_q: str | None = _f(None, "how the critics' target combines the twin target critics: lower (per sample "
                                    "the one with the lower mean: the paper's, the default) or mean (their "
                                    "quantile-wise average: less pessimism compounded through the target)",
                              choices=TARGET_Q)
    lr_final: float = _f(1.0, "learning rates fall linearly to this fraction of their start value at the end "
                              "of --hours (1: constant, the paper)")
    lr_decay_start: float = _f(0.0, "hours of training after which the learning-rate decay begins")
    lr_decay_start_step: int | None = _f(None, "instead of --lr-decay-start: the gradient step at which the decay "
                                               "begins; it then reaches --lr-final at the end of --epochs (needs "
                                               "--epochs: a schedule in gradient steps, the same on every machine)")
    lr_decay_end_step: int | None = _f(None, "with --lr-decay-start-step: the gradient step at which the decay reaches "
                                             "--lr-final, held there for the rest of --epochs (default: the end of "
                                             "--epochs)")
    # schedule
    hours: float = _f(0.0, "wall-clock budget in hours (0: none)")
    epochs: int = _f(0, "stop after this many epochs (0: none)")
    grad_steps_per_epoch: int | None = _f(None, "gradient steps per epoch (default 6000 paper / 1000 compact)")
    utd: float = _f(0.25, "update-to-data ratio: gradient steps per environment step")
    num_envs: int = _f(16, "cars collecting in the vector env")
    chunk_steps: int = _f(8, "steps per car in each collected chunk (weights are synced between chunks)")
    warmup_steps: int = _f(5000, "environment steps of uniform random actions before learning")
    warmup_driver: str = _f("random", "what acts during the warm-up: random (uniform actions, as the paper) or "
                                      "builtin (the built-in AI with --warmup-noise, seeding the replay with driving)")
    warmup_noise: float = _f(0.15, "std of the Gaussian noise added to the built-in AI's (or teacher's) warm-up "
                                   "actions")
    recipe: str = _f("paper", "training recipe: paper (the paper's, with the options as given), teacher-student "
                              "(the built-in AI's demonstrations, a privileged teacher distilled into the vision "
                              "agent) or teacher-student-v2 (the same with the measured exploration options, "
                              "budgets in gradient steps and the student chosen on 10 laps: the shipped Monza "
                              "policies' recipe); docs/training.md, 'Recipes'", choices=RECIPES)
    teacher: str | None = _f(None, "checkpoint of a privileged agent (or of a vision agent, for a vision student: "
                                   "another generation): its critics start this agent's, it drives "
                                   "the warm-up (--warmup-driver teacher) and its actions are distilled into "
                                   "this agent's actor (--distil-weight)")
    extra_teacher: str | None = _f(None, "with --teacher: a second teacher checkpoint (same task and course view) "
                                         "whose actions also label every sampled state; each state's label is the "
                                         "teacher action the critics value highest (a Q-filter), so a student of "
                                         "two teachers fast in different corners can take each corner from the "
                                         "faster. Its critics are not used")
    teacher_hours: float = _f(0.0, "with --recipe teacher-student and an image agent but no --teacher: first train "
                                   "the privileged teacher for this many hours into OUT/teacher, then the "
                                   "student into OUT/student (0: half of --hours)")
    teacher_epochs: int = _f(0, "with --recipe teacher-student-v2 and an image agent but no --teacher: the "
                                "teacher's epochs before the student's --epochs (0: the recipe's 173)")
    teachers: int = _f(1, "with --recipe teacher-student-v2 and an image agent but no --teacher: train 1 or 2 "
                          "privileged teachers side by side (seeds S and S+1, one process each, --threads split "
                          "between them) into OUT/teacher and OUT/teacher_2; with 2 the faster of their best epochs "
                          "on ten flying laps teaches the student (OUT/teacher_choice.json)")
    demo_share: float = _f(0.0, "share of every batch drawn from the warm-up's demonstrations, kept in their own "
                                "replay (RLPD; 0: none, the warm-up only seeds the replay)")
    # replay
    replay_gb: float = _f(2.0, "replay memory budget in GB (sets the capacity)")
    replay_capacity: int = _f(0, "replay capacity in transitions (0: from --replay-gb)")
    save_replay: bool = _f(False, "also save the replay buffer at checkpoints (resume without a refill)")
    # evaluation
    eval_laps: int = _f(2, "flying laps evaluated at the end of each epoch (0: none)")
    eval_max_lap_s: float = _f(300.0, "a lap longer than this ends an evaluation (s)")
    # machinery
    device: str = _f("cpu", "learner device: cpu | cuda | cuda:N")
    threads: int = _f(0, "torch threads (0: the cores available)")
    seed: int = _f(0, "random seed")
    image: bool | None = _f(None, "observe images (default: only when the agent needs them)")
    out: str = _f("runs/run", "run folder (config.json, last.pt, TensorBoard logs)")
    resume: bool = _f(False, "continue the run in --out from its last.pt")
    snapshot_steps: str | None = _f(None, "gradient steps, comma-separated (e.g. 40000,50000): at the end of the "
                                          "epoch that reaches each, keep a copy of the run to branch from in "
                                          "OUT/snapshots/step_N/ (checkpoint, replay, history; about the replay's "
                                          "--replay-gb on disk each; --branch-from)")
    keep_policies_every: int | None = _f(None, "every N gradient steps (at the end of the epoch that reaches a "
                                               "multiple of N) keep the policy with its critics in "
                                               "OUT/policies/step_<steps>.pt (a few MB each; `pixelracer eval`, "
                                               "`video` and --teacher load them; `pixelracer select` ranks them "
                                               "on many laps)")
    select_laps: int = _f(0, "with --keep-policies-every: at the end of `pixelracer train`, drive every kept "
                             "policy this many flying laps and export the fastest with every lap valid to "
                             "OUT/selected.pt, the ranking to OUT/select.json (`pixelracer select`; 0: none)")
    select_from_step: int = _f(0, "with --select-laps: only the policies kept at or after this gradient step")
    branch_from: str | None = _f(None, "start from a snapshot folder of another run (its OUT/snapshots/step_N): "
                                       "its learner, counters, history and replay, then this command's options; "
                                       "--out must be new. Two branches of one snapshot stay identical step for "
                                       "step until their options differ")
    log_every: int = _f(100, "gradient steps between TensorBoard points")
    progress: bool = _f(True, "show a progress bar")
    # distributed training on Ray (docs/distributed.md)
    workers: int = _f(0, "Ray rollout workers, each with --num-envs cars (0: the single-process loop)")
    ray_address: str | None = _f(None, "join this Ray cluster (auto, or HOST:PORT) instead of starting a local Ray")
    sync: bool = _f(False, "synchronous distributed mode: collect a chunk from every worker, then learn (debugging)")
    publish_every: int = _f(32, "gradient steps between weight publications to the rollout workers")
    eval_workers: int = _f(1, "Ray evaluation workers running the epoch-end flying laps (0: in the learner)")
    worker_cpus: float = _f(1.0, "CPUs Ray reserves for each rollout or evaluation worker")

    def __post_init__(self):
        for f in fields(self):   # NaN and infinity pass every comparison below, so reject them first
            v = getattr(self, f.name)
            if _type_of(f) is float and isinstance(v, (int, float)) and not math.isfinite(v):
                raise ValueError(f"{f.name} (--{f.name.replace('_', '-')}) must be a finite number, got {v}")
        check_choice("agent variant", self.agent, VARIANTS)
        check_choice("preset", self.preset, PRESETS)
        check_choice("distribution", self.distribution, DISTRIBUTIONS)
        for name in ("w_off_course", "w_wall"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite weight >= 0, got {v}")
        if self.hours < 0 or self.epochs < 0:
            raise ValueError("hours and epochs must be >= 0")
        if self.w_off_course_late is not None:
            if not (math.isfinite(self.w_off_course_late) and self.w_off_course_late >= 0.0):
                raise ValueError(f"w_off_course_late must be a finite weight >= 0, got {self.w_off_course_late}")
            if self.w_off_course_late_from_step is not None:
                if self.w_off_course_late_from != 0.0:
                    raise ValueError("give the switch of --w-off-course-late in hours (--w-off-course-late-from) "
                                     "or in gradient steps (--w-off-course-late-from-step), not both")
                if self.w_off_course_late_from_step < 0:
                    raise ValueError("w_off_course_late_from_step must be a gradient step >= 0, got "
                                     f"{self.w_off_course_late_from_step}")
            elif not self.hours or not 0.0 <= self.w_off_course_late_from < self.hours:
                raise ValueError("--w-off-course-late needs --hours and --w-off-course-late-from H with "
                                 f"0 <= H < --hours (or --w-off-course-late-from-step N); got H = "
                                 f"{self.w_off_course_late_from}, hours = {self.hours}")
            if self.workers > 0:
                raise ValueError("--w-off-course-late runs in the single-process loop only (use --workers 0)")
        elif self.w_off_course_late_from_step is not None:
            raise ValueError("--w-off-course-late-from-step needs --w-off-course-late W (the weight to switch to)")
        self.snapshot_step_list()                           # checks --snapshot-steps
        if (self.snapshot_steps or self.branch_from) and self.workers > 0:
            raise ValueError("--snapshot-steps and --branch-from run in the single-process loop only (use --workers 0)")
        if self.branch_from and self.resume:
            raise ValueError("--branch-from starts a new run folder from a snapshot; --resume continues --out: "
                             "give one of them")
        if self.pedal_noise_until_step is not None:
            if not self.pedal_noise:
                raise ValueError("--pedal-noise-until-step needs --pedal-noise STD > 0 (the noise to stop)")
            if self.pedal_noise_until_step < 0:
                raise ValueError(f"pedal_noise_until_step must be a gradient step >= 0, got {self.pedal_noise_until_step}")
            if self.workers > 0:
                raise ValueError("--pedal-noise-until-step runs in the single-process loop only (use --workers 0)")
        self._check_late_pedal_noise()
        if self.utd <= 0:
            raise ValueError(f"utd must be > 0, got {self.utd}")
        if self.num_envs < 1 or self.chunk_steps < 1:
            raise ValueError("num_envs and chunk_steps must be >= 1")
        if self.grad_steps_per_epoch is not None and self.grad_steps_per_epoch < 1:
            raise ValueError("grad_steps_per_epoch must be >= 1")
        if self.image is False and self.agent in ("vision", "symmetric"):
            raise ValueError(f"the {self.agent} agent needs images; drop --no-image or use --agent privileged")
        if self.workers < 0 or self.eval_workers < 0 or self.publish_every < 1 or self.worker_cpus < 0:
            raise ValueError("workers and eval_workers must be >= 0, publish_every >= 1, worker_cpus >= 0")
        if self.workers == 0 and (self.ray_address or self.sync):
            raise ValueError("--ray-address and --sync need --workers N (N >= 1)")
        check_choice("warm-up driver", self.warmup_driver, WARMUP_DRIVERS)
        if self.warmup_driver == "teacher" and not self.teacher:
            raise ValueError("--warmup-driver teacher needs --teacher CHECKPOINT")
        if not 0.0 <= self.demo_share < 1.0:
            raise ValueError(f"demo_share must lie in [0, 1), got {self.demo_share}")
        if (self.demo_bc_weight or 0) > 0 and self.demo_share <= 0:
            raise ValueError("--demo-bc-weight clones the demonstrations in each batch: it needs --demo-share > 0")
        if self.demo_share > 0 and self.warmup_driver == "random":
            raise ValueError("--demo-share keeps demonstrations: it needs --warmup-driver builtin or teacher")
        if self.select_laps < 0 or self.select_from_step < 0:
            raise ValueError(f"select_laps and select_from_step must be >= 0, got {self.select_laps} and "
                             f"{self.select_from_step}")
        if self.select_laps and not self.keep_policies_every:
            raise ValueError("--select-laps chooses among kept policies: give --keep-policies-every N as well")
        self._check_selection_has_policies()
        if self.teachers not in (1, 2):
            raise ValueError(f"teachers (--teachers) must be 1 or 2, got {self.teachers}")
        if self.teacher_epochs < 0:
            raise ValueError(f"teacher_epochs must be >= 0, got {self.teacher_epochs}")
        if self.keep_policies_every is not None and self.keep_policies_every < 1:
            raise ValueError(f"keep_policies_every (--keep-policies-every) must be gradient steps >= 1, got "
                             f"{self.keep_policies_every}")
        if self.line_start_share is not None and not 0.0 <= self.line_start_share <= 1.0:
            raise ValueError(f"line_start_share (--line-start-share) must lie in [0, 1], got {self.line_start_share}")
        self.env_option_dict()        # a malformed --env-options is an error before anything runs
        self.critic_widths()          # and so is a malformed --critic-hidden
        if self.teacher and self.workers > 0:
            raise ValueError("--teacher runs in the single-process loop only (use --workers 0)")
        if self.extra_teacher and not self.teacher:
            raise ValueError("--extra-teacher adds a second teacher to --teacher CHECKPOINT: give --teacher as well "
                             "(its critics start the student's)")
        if self.extra_teacher and (self.distil_weight or 0) <= 0:
            raise ValueError("--extra-teacher labels states for the distillation: it needs --distil-weight > 0")
        if self.teacher_hours < 0 or not math.isfinite(self.teacher_hours):
            raise ValueError(f"teacher_hours must be a finite number >= 0, got {self.teacher_hours}")
        if self.warmup_noise < 0:
            raise ValueError(f"warmup_noise must be >= 0, got {self.warmup_noise}")
        if self.workers > 0 and (self.ai_label_weight or 0) > 0:
            raise ValueError("--ai-label-weight labels states in the single-process loop only (use --workers 0)")
        if self.workers > 0 and self.warmup_driver != "random":
            raise ValueError("--warmup-driver builtin runs in the single-process loop only (use --workers 0)")
        if not 0.0 < self.lr_final <= 1.0:
            raise ValueError(f"lr_final must lie in (0, 1], got {self.lr_final}")
        if self.lr_decay_start_step is not None:
            self._check_step_lr_schedule()
        elif self.lr_decay_end_step is not None:
            raise ValueError("--lr-decay-end-step ends a decay in gradient steps: give --lr-decay-start-step too")
        else:
            if self.lr_final < 1.0 and self.hours <= 0:
                raise ValueError("--lr-final needs a wall-clock budget (--hours) to decay over, or --epochs "
                                 "with --lr-decay-start-step N (a schedule in gradient steps)")
            if self.lr_decay_start < 0 or (self.lr_final < 1.0 and self.lr_decay_start >= self.hours):
                raise ValueError(f"lr_decay_start must lie in [0, hours), got {self.lr_decay_start} "
                                 f"(hours {self.hours})")
        if not (self.device == "cpu" or self.device.startswith("cuda")):
            raise ValueError(f"device must be cpu, cuda or cuda:N, got {self.device!r}")

    # ---- resolution ----
    @property
    def epoch_steps(self) -> int:
        if self.grad_steps_per_epoch is not None:
            return self.grad_steps_per_epoch
        return 6000 if self.preset == "paper" else 1000

    def _check_step_lr_schedule(self) -> None:
        if self.lr_decay_start != 0.0:
            raise ValueError("give the start of the learning-rate decay in hours (--lr-decay-start) or in "
                             "gradient steps (--lr-decay-start-step), not both")
        if self.lr_final >= 1.0:
            raise ValueError("--lr-decay-start-step starts a decay to --lr-final: give --lr-final F with 0 < F < 1")
        end = self.epochs * self.epoch_steps
        if end <= 0:
            raise ValueError("--lr-decay-start-step decays to --lr-final at the end of --epochs: give --epochs E")
        if not 0 <= self.lr_decay_start_step < end:
            raise ValueError(f"lr_decay_start_step must lie in [0, epochs x grad steps per epoch = {end}), got "
                             f"{self.lr_decay_start_step}")
        if self.lr_decay_end_step is not None and not self.lr_decay_start_step < self.lr_decay_end_step <= end:
            raise ValueError(f"lr_decay_end_step must lie in (lr_decay_start_step = {self.lr_decay_start_step}, "
                             f"epochs x grad steps per epoch = {end}], got {self.lr_decay_end_step}")

    def lr_scale(self, elapsed_h: float, grad_step: int = 0) -> float:
        """The learning-rate multiplier after `elapsed_h` hours and `grad_step` gradient steps of training:
        1 until the decay starts (--lr-decay-start hours, or --lr-decay-start-step), then linear down to
        --lr-final at the end of the budget (--hours, or --epochs for a schedule in steps, or
        --lr-decay-end-step), held there after it."""
        if self.lr_final >= 1.0:
            return 1.0
        if self.lr_decay_start_step is not None:
            end_step = self.lr_decay_end_step if self.lr_decay_end_step is not None else self.epochs * self.epoch_steps
            now, start, end = float(grad_step), float(self.lr_decay_start_step), float(end_step)
        else:
            now, start, end = elapsed_h, self.lr_decay_start, self.hours
        if now <= start:
            return 1.0
        frac = min(1.0, (now - start) / (end - start))
        return 1.0 + frac * (self.lr_final - 1.0)

    def reward_at(self, elapsed_h: float, grad_step: int = 0):
        """The collection's reward weights after `elapsed_h` hours and `grad_step` gradient steps of
        training (None: those of `env_config`, unchanged)."""
        if self.w_off_course_late is None:
            return None
        if self.w_off_course_late_from_step is not None:
            if grad_step < self.w_off_course_late_from_step:
                return None
        elif elapsed_h < self.w_off_course_late_from:
            return None
        from ..env.reward import RewardConfig
        return RewardConfig(w_off_course=self.w_off_course_late, w_wall=self.w_wall, wall_margin_m=self.wall_margin,
                            w_tyres_off=self.w_tyres_off, edge_margin_m=self.edge_margin,
                            edge_price=self.edge_price)

    def snapshot_step_list(self) -> list[int]:
        """--snapshot-steps as sorted gradient steps (empty: none)."""
        if not self.snapshot_steps:
            return []
        try:
            steps = sorted({int(x) for x in str(self.snapshot_steps).split(",") if x.strip()})
        except ValueError:
            raise ValueError(f"snapshot_steps (--snapshot-steps) must be gradient steps separated by commas, "
                             f"e.g. 40000,50000; got {self.snapshot_steps!r}") from None
        if not steps or steps[0] < 1:
            raise ValueError(f"snapshot_steps (--snapshot-steps) must be gradient steps >= 1, got {self.snapshot_steps!r}")
        return steps

    def keeps_policy_at(self, grad_step: int, epoch_steps: int) -> bool:
        """Whether the epoch that ended at `grad_step` (after `epoch_steps` steps) reached a multiple of
        --keep-policies-every (so a policy is kept there)."""
        n = self.keep_policies_every
        return bool(n) and grad_step // n > max(grad_step - epoch_steps, 0) // n

    def kept_policy_steps(self) -> list[int]:
        """The gradient steps at which a run of --epochs keeps its policy (--keep-policies-every); [] when
        either is not given (a run budgeted in hours alone ends where its clock says)."""
        if not (self.epochs and self.keep_policies_every):
            return []
        g = self.epoch_steps
        return [e * g for e in range(1, self.epochs + 1) if self.keeps_policy_at(e * g, g)]

    def _check_selection_has_policies(self) -> None:
        """With --select-laps and --epochs, some policy must be kept at or after --select-from-step; otherwise
        the selection would only fail after the whole training."""
        if not (self.select_laps and self.epochs and self.keep_policies_every):
            return
        kept = self.kept_policy_steps()
        if any(step >= self.select_from_step for step in kept):
            return
        total = self.epochs * self.epoch_steps
        where = f"it keeps policies at steps {kept[0]:,}-{kept[-1]:,}" if kept else "it keeps no policy at all"
        raise ValueError(f"--select-laps chooses among the policies kept from step {self.select_from_step:,} on "
                         f"(--select-from-step), but {self.epochs} epochs of {self.epoch_steps:,} gradient steps "
                         f"({total:,} in all) with --keep-policies-every {self.keep_policies_every:,}: {where}. "
                         f"Lower --keep-policies-every or --select-from-step, or train more --epochs")

    def _check_late_pedal_noise(self) -> None:
        step, share = self.pedal_noise_late_from_step, self.pedal_noise_late_share
        if step is None and share is None:
            return
        if step is None or share is None:
            raise ValueError("--pedal-noise-late-from-step N and --pedal-noise-late-share S go together (from step "
                             "N on, the pedal noise on a share S of the cars)")
        if not self.pedal_noise:
            raise ValueError("--pedal-noise-late-from-step needs --pedal-noise STD > 0 (the noise to turn on again)")
        if not 0.0 < share <= 1.0:
            raise ValueError(f"pedal_noise_late_share (--pedal-noise-late-share) must lie in (0, 1], got {share}")
        if step < (self.pedal_noise_until_step or 0):
            raise ValueError(f"pedal_noise_late_from_step must be a gradient step >= --pedal-noise-until-step "
                             f"({self.pedal_noise_until_step or 0}), got {step}")
        if self.workers > 0:
            raise ValueError("--pedal-noise-late-from-step runs in the single-process loop only (use --workers 0)")

    def pedal_noise_at(self, grad_step: int) -> tuple[float, float | None] | None:
        """The collection's pedal noise after `grad_step` gradient steps: (std, share of the cars, None for
        the cars it had), or None for the agent's own, unchanged."""
        if self.pedal_noise_late_from_step is not None and grad_step >= self.pedal_noise_late_from_step:
            return float(self.pedal_noise), self.pedal_noise_late_share
        if self.pedal_noise_until_step is None or grad_step < self.pedal_noise_until_step:
            return None
        return 0.0, None

    @property
    def uses_image(self) -> bool:
        return self.agent != "privileged" if self.image is None else bool(self.image)

    def critic_widths(self) -> tuple[int, ...] | None:
        """--critic-hidden as layer widths (None: the preset's)."""
        if self.critic_hidden is None:
            return None
        from ..commands.options import layer_widths
        try:
            return layer_widths(str(self.critic_hidden))
        except argparse.ArgumentTypeError as exc:
            raise ValueError(f"critic_hidden (--critic-hidden) {exc}") from None

    def agent_config(self) -> AgentConfig:
        return AgentConfig.from_preset(self.preset, self.agent, distribution=self.distribution,
                                       batch_size=self.batch_size, actor_lr=self.actor_lr, critic_lr=self.critic_lr,
                                       std_min=self.std_min, actor_avg_tau=self.actor_avg_tau,
                                       critic_layer_norm=self.critic_layer_norm, critic_hidden=self.critic_widths(),
                                       distil_weight=self.distil_weight if self.teacher else None,
                                       distil_weight_final=self.distil_weight_final,
                                       distil_anneal_steps=self.distil_anneal_steps,
                                       demo_bc_weight=self.demo_bc_weight, demo_bc_steps=self.demo_bc_steps,
                                       aux_course_weight=self.aux_course_weight,
                                       actor_course_noise_lat=self.actor_course_noise_lat,
                                       actor_course_noise_long=self.actor_course_noise_long,
                                       actor_course_noise_yaw=self.actor_course_noise_yaw,
                                       ai_label_weight=self.ai_label_weight,
                                       ai_label_weight_final=self.ai_label_weight_final,
                                       ai_label_steps=self.ai_label_steps,
                                       ai_label_action=self.ai_label_action, actor_q=self.actor_q, target_q=self.target_q,
                                       n_step=self.n_step, gamma=self.gamma,
                                       pedal_noise=self.pedal_noise, pedal_noise_rho=self.pedal_noise_rho,
                                       pedal_noise_share=self.pedal_noise_share,
                                       steer_noise=self.steer_noise, steer_noise_rho=self.steer_noise_rho,
                                       steer_noise_share=self.steer_noise_share,
                                       throttle_probe_rate=self.throttle_probe_rate,
                                       throttle_probe_steps=self.throttle_probe_steps,
                                       throttle_probe_share=self.throttle_probe_share)

    def env_config(self):
        from ..env import EnvConfig
        from ..env.reward import RewardConfig
        reward = RewardConfig(w_off_course=self.w_off_course, w_wall=self.w_wall, wall_margin_m=self.wall_margin,
                            w_tyres_off=self.w_tyres_off, edge_margin_m=self.edge_margin,
                            edge_price=self.edge_price)
        extra = {} if self.line_start_share is None else {"line_start_share": self.line_start_share}
        return EnvConfig(scenario=self.scenario, track=self.track, car=self.car, tyre=self.tyre,
                         condition=self.condition, image=self.uses_image, reward=reward, **extra,
                         **self.env_option_dict())

    def env_option_dict(self) -> dict:
        """--env-options parsed and checked: a JSON object whose keys are EnvConfig fields that the
        other options do not set already."""
        if not self.env_options:
            return {}
        import json

        from ..env import EnvConfig
        try:
            opts = json.loads(self.env_options)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--env-options is not valid JSON ({exc}): {self.env_options!r}") from None
        if not isinstance(opts, dict):
            raise ValueError(f"--env-options must be a JSON object of EnvConfig fields, got {self.env_options!r}")
        known = {f.name for f in fields(EnvConfig)}
        set_here = {"scenario", "track", "car", "tyre", "condition", "image", "reward", "line_start_share"}
        unknown = sorted(set(opts) - known)
        if unknown:
            raise ValueError(f"--env-options: unknown EnvConfig field(s) {unknown}; allowed: "
                             f"{', '.join(sorted(known - set_here))}")
        clash = sorted(set(opts) & set_here)
        if clash:
            raise ValueError(f"--env-options: {clash} are set by their own options (--track, --image, --w-..., "
                             "--line-start-share)")
        return opts

    def torch_threads(self) -> int:
        if self.threads > 0:
            return self.threads
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def resolved(self) -> dict:
        """The config with everything derived filled in (what config.json holds)."""
        d = self.to_dict()
        d["grad_steps_per_epoch"] = self.epoch_steps
        d["image"] = self.uses_image
        d["agent_config"] = self.agent_config().to_dict()
        d["env_config"] = self.env_config().to_dict()
        return d

    def replace(self, **changes) -> "TrainConfig":
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})


# ---- the command line, derived from the dataclass ----
def _type_of(f) -> type:
    t = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    for name, typ in (("bool", bool), ("int", int), ("float", float), ("str", str)):
        if t.startswith(name):
            return typ
    return str


def add_arguments(p: argparse.ArgumentParser) -> None:
    """One option per TrainConfig field (bools as --x / --no-x); defaults stay None (= the dataclass's)."""
    for f in fields(TrainConfig):
        flag = "--" + f.name.replace("_", "-")
        help_ = f.metadata.get("help", "")
        typ = _type_of(f)
        if typ is bool:
            p.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None, help=help_)
        else:
            kw = {"choices": f.metadata["choices"]} if "choices" in f.metadata else {}
            p.add_argument(flag, dest=f.name, type=typ, default=None, metavar=f.name.upper(),
                           help=f"{help_} (default: {f.default})", **kw)


def from_args(args: argparse.Namespace) -> TrainConfig:
    return with_recipe(given_options(args))


def with_recipe(given: dict) -> TrainConfig:
    """The config of the options `given`, with their recipe's defaults wherever an option is not given."""
    return TrainConfig(**recipe_options(given))


def recipe_options(given: dict) -> dict:
    """The options `given` on top of their recipe's defaults (--env-options merged key by key)."""
    recipe = given.get("recipe", TrainConfig.recipe)
    check_choice("recipe", recipe, RECIPES)
    base = dict(RECIPE_DEFAULTS[recipe])
    if recipe in TWO_STAGE_RECIPES and given.get("teacher"):
        base.update(STUDENT_DEFAULTS)
    if recipe == "teacher-student-v2":
        if given.get("teacher"):
            base.update(V2_STUDENT_DEFAULTS)
        elif given.get("agent", TrainConfig.agent) == "privileged":
            base.update(V2_TEACHER_DEFAULTS)
            _check_v2_decay_in_steps(given)
    merged = {**base, **given}
    if base.get("env_options") and given.get("env_options"):
        merged["env_options"] = _merged_env_options(base["env_options"], given["env_options"])
    return merged


def _check_v2_decay_in_steps(given: dict) -> None:
    if given.get("lr_decay_start") and given.get("lr_decay_start_step") is None:
        raise ValueError(f"--recipe teacher-student-v2's teacher decays its learning rate from gradient step "
                         f"{V2_TEACHER_DEFAULTS['lr_decay_start_step']:,} (the same on every machine): move it with "
                         f"--lr-decay-start-step N, not --lr-decay-start {given['lr_decay_start']} (hours)")


def _merged_env_options(recipe_json: str, given_json: str) -> str:
    import json
    try:
        given = json.loads(given_json)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--env-options is not valid JSON ({exc}): {given_json!r}") from None
    if not isinstance(given, dict):
        raise ValueError(f"--env-options must be a JSON object of EnvConfig fields, got {given_json!r}")
    return json.dumps({**json.loads(recipe_json), **given})


def given_options(args: argparse.Namespace) -> dict:
    return {f.name: getattr(args, f.name) for f in fields(TrainConfig) if getattr(args, f.name, None) is not None}
