"""`pixelracer eval`: flying laps of trained policies, against the built-in AI and the reference lap.

    pixelracer eval --checkpoint runs/s0/best.pt [--checkpoint runs/s1/best.pt ...] --laps 100 --cars 10
                    [--out DIR] [--db FILE | --no-store] [--json]

Each checkpoint drives --laps flying laps, --cars cars at once in one batched world (same starts
for every checkpoint); the laps of all checkpoints are pooled for the statistics (min, mean,
median, std, IQR, share faster than the reference and the built-in AI, one-sided Wilcoxon test,
p < 0.001). Every lap goes into the lap store. --out writes eval.json and laps.png there.
"""
from __future__ import annotations

import argparse
import json

from .options import positive_float


def add_parser(sub) -> None:
    p = sub.add_parser("eval", help="evaluate checkpoints with flying laps (batched, pooled, lap statistics)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, action="extend", nargs="+", metavar="FILE",
                   help="a checkpoint written by `pixelracer train` (best.pt, last.pt); repeat it (or give several) "
                        "to pool the laps of several runs, e.g. one per seed")
    p.add_argument("--laps", type=int, default=10,
                   help="flying laps of each checkpoint, over all its cars (default 10)")
    p.add_argument("--cars", type=int, default=None,
                   help="cars driving at once in the batched world (default: one a lap, at most 10)")
    p.add_argument("--max-lap-s", type=positive_float, default=300.0,
                   help="a lap longer than this ends a car's run (s)")
    p.add_argument("--seed", type=int, default=0, help="seeds the cars' starts and random generators")
    p.add_argument("--weights", choices=("average", "current"), default="average",
                   help="average: the averaged actor the run's evaluations drove (the current actor when the run "
                        "kept none); current: the actor as last trained (default: average)")
    p.add_argument("--out", metavar="DIR", help="write eval.json and the lap-time plot laps.png into this folder")
    p.add_argument("--db", metavar="FILE", help="the lap store to record every lap into (default: the store's "
                                                "default file, docs/laps.md)")
    p.add_argument("--no-store", action="store_true", help="do not record the laps in the lap store")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..analysis.checkpoint_eval import evaluate_checkpoints, prepare_out_dir, store_laps, write_outputs
    if args.laps < 1:
        raise ValueError(f"--laps must be >= 1, got {args.laps}")
    if args.cars is not None and args.cars < 1:
        raise ValueError(f"--cars must be >= 1, got {args.cars}")
    if args.no_store and args.db:
        raise ValueError("--db and --no-store contradict each other: give one")
    if args.out:
        prepare_out_dir(args.out)
    out, evaluated = evaluate_checkpoints(args.checkpoint, args.laps, args.cars, args.max_lap_s, args.seed,
                                          args.weights, trajectories=not args.no_store)
    out["store"] = {"skipped": True} if args.no_store else store_laps(evaluated, args.db, args.seed)
    if args.out:
        write_outputs(out, args.out)
    if args.json:
        print(json.dumps(out, indent=2, default=str))
        return 0
    print_report(out)
    return 0


def _stretches(per_lap: list | None, lap: int, label: str = "") -> list[str]:
    """'1,234-1,262 m' for each stretch of lap `lap` (1-based) in a per-lap list of [from, to]."""
    if not per_lap or lap > len(per_lap):
        return []
    return [f"{label}{a:,.0f}-{b:,.0f} m" if b != a else f"{label}{a:,.0f} m" for a, b in per_lap[lap - 1]]


def print_checkpoint(e: dict) -> None:
    """One checkpoint's laps: each lap, why an invalid one is, where a car's run ended early."""
    print(f"{e['checkpoint']}: {e['agent']} / {e['preset']} ({e['weights']} actor) on {e['task']}")
    print(f"laps: {e['laps_completed']} of {e['laps_requested']} completed by {e['cars']} car"
          f"{'s' if e['cars'] != 1 else ''}, {e['valid_laps']} valid "
          f"(stopped: {e['stop_reason']}; progress {e['progress_m'] or 0:.0f} m a car; {e['eval_wall_s']:.1f} s)")
    off, wall = e.get("off_course_s") or [], e.get("wall_contact_s") or []
    for i, (t, v) in enumerate(zip(e["lap_times_s"], e["valid"]), 1):
        why = ""
        if not v and i <= min(len(off), len(wall)):
            why = f" (off course {off[i - 1]:.2f} s, wall contact {wall[i - 1]:.2f} s"
            where = _stretches(e.get("off_course_at_m"), i) + _stretches(e.get("wall_contact_at_m"), i, "wall ")
            why += f"; at {', '.join(where)})" if where else ")"
        car = f" [car {e['lap_car'][i - 1]}]" if e["cars"] > 1 else ""
        print(f"  lap {i:2d}: {t:8.3f} s {'valid' if v else 'INVALID'}{car}{why}")
    stop = e.get("stop") or {}
    if stop.get("reason") not in (None, "laps done"):
        where = _stretches([stop.get("off_course_at") or []], 1) + _stretches([stop.get("wall_at") or []], 1, "wall ")
        lap = f"timed lap {stop['lap']}" if stop.get("lap") else "the out-lap"
        car = f"car {stop['car']} " if e["cars"] > 1 and "car" in stop else ""
        print(f"  {car}ended in {lap} at {stop.get('s_m', 0):,.0f} m, {stop.get('speed_kmh', 0):.0f} km/h: "
              f"{stop['reason']}" + (f" ({stop['lap_limit_s']:.0f} s)" if stop["reason"] == "lap time limit" else "")
              + (f"; that lap off course / in the wall at {', '.join(where)}" if where else ""))


def print_stats(out: dict) -> None:
    """The pooled lap statistics and the tests against the reference lap and the built-in AI."""
    s = out["stats"]["summary"]
    pooled = f" pooled over {len(out['checkpoints'])} checkpoints" if len(out["checkpoints"]) > 1 else ""
    if s["n"] == 0:
        print(f"valid laps{pooled}: none")
        return
    print(f"valid laps{pooled}: {s['n']} of {out['laps_completed']}; best {s['min_s']:.3f} s, mean {s['mean_s']:.3f}, "
          f"median {s['median_s']:.3f}, std {s['std_s']:.3f}, IQR {s['iqr_s']:.3f} s")
    for name, label in (("reference", "reference lap"), ("builtin_ai", "built-in AI")):
        t = out["stats"]["vs"].get(name)
        if t is None:
            continue
        p = "-" if t["p_value"] is None else f"{t['p_value']:.3g}"
        verdict = "significant" if t["significant"] else "not significant"
        print(f"  vs {label} {t['reference_s']:.3f} s: {t['faster']} of {t['n']} faster "
              f"({100 * t['share_faster']:.0f} %), one-sided Wilcoxon p = {p} ({verdict} at p < {t['alpha']:g})")


def print_report(out: dict) -> None:
    """The text report of `pixelracer eval`."""
    for e in out["checkpoints"]:
        print_checkpoint(e)
    if out["best_valid_lap_s"] is not None:
        print(f"best valid lap {out['best_valid_lap_s']:.3f} s; mean {out['mean_valid_lap_s']:.3f} "
              f"+- {out['std_valid_lap_s']:.3f} s")
    print_stats(out)
    ref = out["reference"]
    if ref.get("available"):
        for k, label in (("builtin_ai_best_lap_s", "built-in AI best lap"), ("reference_lap_s", "reference lap")):
            if ref.get(k) is not None:
                gap = out.get("gap_to_builtin_ai_s" if k.startswith("builtin") else "gap_to_reference_s")
                print(f"{label}: {ref[k]:.3f} s" + (f" (gap {gap:+.3f} s)" if gap is not None else ""))
    else:
        print(f"comparison: {ref.get('note')}")
    print(f"protocol: {out['protocol']}")
    store = out.get("store") or {}
    if not store.get("skipped"):
        print(f"lap store: {store.get('laps', 0)} laps recorded in {store.get('db')}")
    if out.get("out"):
        print(f"written: {out['out']['json']}, {out['out']['plot']}")
