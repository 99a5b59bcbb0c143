"""`pixelracer eval`: flying laps of a trained policy, against the built-in AI and the reference lap.

    pixelracer eval --checkpoint runs/x/last.pt --laps 10 [--json]
"""
from __future__ import annotations

import argparse
import json

from .options import positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("eval", help="evaluate a checkpoint with flying laps", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a checkpoint written by `pixelracer train` (last.pt)")
    p.add_argument("--laps", type=int, default=10, help="flying laps (default 10)")
    p.add_argument("--max-lap-s", type=positive_float, default=300.0, help="a lap longer than this ends the run (s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="average: the averaged actor the run's evaluations drove (the current actor when the run "
                        "kept none); current: the actor as last trained (default: average)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def evaluate_checkpoint(path: str, laps: int = 10, max_lap_s: float = 300.0, seed: int = 0,
                        weights: str = "average") -> dict:
    from ..train.checkpoint import env_config_from_checkpoint, policy_from_checkpoint
    from ..train.evaluate import compare, flying_laps, reference_times
    if laps < 1:
        raise ValueError(f"--laps must be >= 1, got {laps}")
    policy, ck = policy_from_checkpoint(path, weights=weights)
    env_d = dict(ck["env_config"])
    env_cfg = env_config_from_checkpoint(ck)
    res = flying_laps(env_cfg, policy.driver(deterministic=True), laps, max_lap_s, seed=seed)
    ref = reference_times(env_cfg.scenario, env_d.get("track"), env_d.get("car"), env_d.get("tyre"))
    state = ck.get("train_state", {})
    return {
        "checkpoint": path, "agent": ck["agent_config"]["variant"], "preset": ck["agent_config"]["preset"],
        "weights": policy.weights,
        "task": {"scenario": env_cfg.scenario, **env_cfg.resolved()},
        "trained": {k: state.get(k) for k in ("epoch", "env_steps", "grad_steps", "wall_s")},
        "laps_requested": laps, "lap_times_s": res["lap_times"], "valid": res["valid"],
        # per lap: seconds with the car off the course and in wall contact (why a lap is invalid)
        "off_course_s": res.get("off_course_s"), "wall_contact_s": res.get("wall_s"),
        # ... and where: per lap, the stretches [from, to] in metres from the line
        "off_course_at_m": res.get("off_course_at"), "wall_contact_at_m": res.get("wall_at"),
        "laps_completed": res["laps_completed"], "valid_laps": res["valid_laps"],
        "best_valid_lap_s": res["best_valid_lap_s"], "mean_valid_lap_s": res["mean_valid_lap_s"],
        "std_valid_lap_s": res["std_valid_lap_s"], "progress_m": res.get("progress_m"),
        "stop_reason": res.get("stop_reason"), "stop": res.get("stop"), "protocol": res.get("protocol"),
        "reference": ref, **compare(res, ref),
    }


def _stretches(per_lap: list | None, lap: int, label: str = "") -> list[str]:
    """'1,234-1,262 m' for each stretch of lap `lap` (1-based) in a per-lap list of [from, to]."""
    if not per_lap or lap > len(per_lap):
        return []
    return [f"{label}{a:,.0f}-{b:,.0f} m" if b != a else f"{label}{a:,.0f} m" for a, b in per_lap[lap - 1]]


def run(args: argparse.Namespace) -> int:
    out = evaluate_checkpoint(args.checkpoint, args.laps, args.max_lap_s, args.seed, args.weights)
    if args.json:
        print(json.dumps(out, indent=2, default=str))
        return 0
    print(f"{out['agent']} / {out['preset']} ({out['weights']} actor) on {out['task']}")
    print(f"laps: {out['laps_completed']} of {out['laps_requested']} completed, {out['valid_laps']} valid "
          f"(stopped: {out['stop_reason']}; progress {out['progress_m'] or 0:.0f} m)")
    off, wall = out.get("off_course_s") or [], out.get("wall_contact_s") or []
    for i, (t, v) in enumerate(zip(out["lap_times_s"], out["valid"]), 1):
        why = ""
        if not v and i <= min(len(off), len(wall)):
            why = f" (off course {off[i - 1]:.2f} s, wall contact {wall[i - 1]:.2f} s"
            where = _stretches(out.get("off_course_at_m"), i) + _stretches(out.get("wall_contact_at_m"), i, "wall ")
            why += f"; at {', '.join(where)})" if where else ")"
        print(f"  lap {i:2d}: {t:8.3f} s {'valid' if v else 'INVALID'}{why}")
    stop = out.get("stop") or {}
    if stop.get("reason") not in (None, "laps done"):
        where = _stretches([stop.get("off_course_at") or []], 1) + _stretches([stop.get("wall_at") or []], 1, "wall ")
        lap = f"timed lap {stop['lap']}" if stop.get("lap") else "the out-lap"
        print(f"  ended in {lap} at {stop.get('s_m', 0):,.0f} m, {stop.get('speed_kmh', 0):.0f} km/h: {stop['reason']}"
              + (f" ({stop['lap_limit_s']:.0f} s)" if stop["reason"] == "lap time limit" else "")
              + (f"; that lap off course / in the wall at {', '.join(where)}" if where else ""))
    if out["best_valid_lap_s"] is not None:
        print(f"best valid lap {out['best_valid_lap_s']:.3f} s; mean {out['mean_valid_lap_s']:.3f} "
              f"+- {out['std_valid_lap_s']:.3f} s")
    ref = out["reference"]
    if ref.get("available"):
        for k, label in (("builtin_ai_best_lap_s", "built-in AI best lap"), ("reference_lap_s", "reference lap")):
            if k in ref:
                gap = out.get("gap_to_builtin_ai_s" if k.startswith("builtin") else "gap_to_reference_s")
                print(f"{label}: {ref[k]:.3f} s" + (f" (gap {gap:+.3f} s)" if gap is not None else ""))
    else:
        print(f"comparison: {ref.get('note')}")
    print(f"protocol: {out['protocol']}")
    return 0
