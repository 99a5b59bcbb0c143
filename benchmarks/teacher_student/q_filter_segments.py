"""Where a two-teacher student's critics prefer which teacher: the Q-filter's choice per segment of a lap.

    python benchmarks/teacher_student/q_filter_segments.py runs/st_dual_s0/policies/step_10000.pt \
        --teacher policies/teachers/monza_ls50_teacher.pt --extra-teacher policies/teachers/monza_tcn_teacher.pt \
        --json benchmarks/teacher_student/monza_dual_s0_qfilter_segments.json

Drives one flying lap with the student (deterministically, the protocol of `pixelracer eval`), and on each
of its states asks both teachers for their action and the student's critics (those of the checkpoint
given, a kept policy with critics) for each action's value, as `--extra-teacher` does in training
(`QRSAC.teacher_labels`). Prints, per named segment of the track: the share of states labelled by the
first teacher, the mean value gap (first minus extra) and the mean distance between the teachers' actions;
beside `pixelracer compare --checkpoint A B` (each teacher's time per segment) it shows whether the critics
pick the teacher that is faster there.
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
import torch

from pixelracer.agent import AgentConfig
from pixelracer.agent.qrsac import QRSAC
from pixelracer.analysis.compare import track_segments
from pixelracer.env import RacingEnv
from pixelracer.env.flying_lap import FlyingLapProtocol, flying_lap_config, run_flying_laps
from pixelracer.train.checkpoint import atomic_json, env_config_from_checkpoint, load_checkpoint, policy_from_checkpoint
from pixelracer.train.loop import load_teacher


def student_lap_states(path: str) -> tuple[dict, list[float], object, object]:
    """The critic inputs (course, proprio) and distance along the lap of every step of the student's flying lap."""
    pol, ck = policy_from_checkpoint(path, weights="average")
    env_cfg = env_config_from_checkpoint(ck)
    protocol = FlyingLapProtocol(laps=1)
    length = float(RacingEnv(env_cfg).core.track.length)
    env = RacingEnv(flying_lap_config(env_cfg, protocol, length))
    drive = pol.driver(deterministic=True)
    rows = {"course": [], "proprio": [], "s": [], "lap": []}

    def step(obs, info):
        rows["course"].append(np.asarray(obs["course"], np.float32))
        rows["proprio"].append(np.asarray(obs["proprio"], np.float32))
        rows["s"].append(float(info["s"]))
        rows["lap"].append(int(info.get("lap", 0)))
        return drive(obs)

    res = run_flying_laps(env, step, protocol)
    return rows, list(res.lap_times), env_cfg, env


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint", help="the student's checkpoint or kept policy (with critics)")
    ap.add_argument("--teacher", required=True)
    ap.add_argument("--extra-teacher", required=True)
    ap.add_argument("--json", default=None, help="also write the table here (atomically)")
    args = ap.parse_args(argv)
    ck = load_checkpoint(args.checkpoint)
    if "critics" not in ck["learner"]:
        sys.exit(f"{args.checkpoint} holds no critics: give a training checkpoint or a kept policy")
    torch.set_num_threads(2)
    rows, lap_times, env_cfg, env = student_lap_states(args.checkpoint)
    shapes = {k: tuple(v) for k, v in ck["obs_shapes"].items()}
    cfg = AgentConfig(**{k: v for k, v in ck["agent_config"].items() if k in AgentConfig.__dataclass_fields__})
    learner = QRSAC(cfg, shapes, ck.get("proprio_names"), seed=0)
    learner.critics.load_state_dict(ck["learner"]["critics"])
    first = load_teacher(args.teacher, env_cfg, shapes, need_critics=False)["actor"]
    extra = load_teacher(args.extra_teacher, env_cfg, shapes, need_critics=False)["actor"]
    learner.set_teacher(first, extra=[extra])
    obs = {"course": torch.as_tensor(np.stack(rows["course"])), "proprio": torch.as_tensor(np.stack(rows["proprio"]))}
    with torch.no_grad():
        actions = torch.stack([t(obs).mode for t in (first, extra)])
        values = torch.stack([torch.minimum(*(c(obs, a).mean(dim=1) for c in learner.critics)) for a in actions])
    choice = (values[1] > values[0]).numpy()
    gap = (values[0] - values[1]).numpy()
    dist = (actions[0] - actions[1]).norm(dim=-1).numpy()
    s = np.asarray(rows["s"])
    table = []
    for name, lo, hi in track_segments(env.core.track):
        m = (s >= lo) & (s < hi)
        if not m.any():
            continue
        table.append({"segment": name, "from_m": lo, "to_m": hi, "states": int(m.sum()),
                      "first_teacher_share": float(1.0 - choice[m].mean()), "mean_value_gap": float(gap[m].mean()),
                      "mean_action_distance": float(dist[m].mean())})
    print(f"student lap(s): {[round(t, 3) for t in lap_times]}; states {len(s)}; first teacher's share "
          f"{1.0 - choice.mean():.3f}")
    print(f"{'segment':32s} {'states':>6s} {'first':>6s} {'Q gap':>8s} {'|da|':>6s}")
    for r in table:
        print(f"{r['segment']:32s} {r['states']:6d} {r['first_teacher_share']:6.2f} {r['mean_value_gap']:8.3f} "
              f"{r['mean_action_distance']:6.3f}")
    if args.json:
        atomic_json({"checkpoint": args.checkpoint, "teacher": args.teacher, "extra_teacher": args.extra_teacher,
                     "student_lap_s": lap_times, "first_teacher_share": float(1.0 - choice.mean()),
                     "segments": table}, args.json)


if __name__ == "__main__":
    main()
