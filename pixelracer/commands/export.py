"""`pixelracer export`: a policy-only copy of a training checkpoint (a few MB, for sharing or shipping).

    pixelracer export --checkpoint runs/x/last.pt --out policies/monza_vision.pt

Keeps the actor and the averaged actor with everything needed to drive them (agent and env configs,
observation shapes), not the critics, optimisers or replay; `pixelracer eval --checkpoint` and
`pixelracer video --checkpoint` load the result as they load any checkpoint. `--with-critics` keeps
the critics and target critics too (a teacher file, a few MB more): `pixelracer train --teacher FILE`
starts a student from it without the teacher's run folder.

Given several checkpoints of one run, it writes their weight average instead (each counts once; the
actor and the averaged actor averaged separately), for example the policies a run kept 1,000 steps
apart (docs/evaluation.md, "Averaging kept policies"):

    pixelracer export --checkpoint runs/x/policies/step_{9000,10000,11000}.pt --out runs/x/avg_9k-11k.pt
"""
from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write a policy-only copy of a checkpoint (actor weights and config)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, nargs="+",
                   help="a training checkpoint (last.pt, best.pt); several of one run: write their weight average")
    p.add_argument("--out", required=True, help="the policy file to write (.pt)")
    p.add_argument("--with-critics", action="store_true",
                   help="keep the critics and target critics too (a teacher file for `train --teacher`)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..train.checkpoint import average_policies, export_policy
    if not args.out.endswith(".pt"):
        raise ValueError(f"--out {args.out!r}: a policy file ends in .pt")
    if len(args.checkpoint) > 1:
        if args.with_critics:
            raise ValueError("--with-critics keeps one checkpoint's critics; with several --checkpoint files the "
                             "export is a weight average of their policies only")
        summary = average_policies(args.checkpoint, args.out)
    else:
        summary = export_policy(args.checkpoint[0], args.out, with_critics=args.with_critics)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"wrote {summary['checkpoint']} ({summary['bytes'] / 1e6:.1f} MB: {', '.join(summary['kept'])}; "
              f"{summary['grad_steps']} gradient steps)")
        if "averaged_from" in summary:
            steps = ", ".join(str(s) for s in summary["averaged_grad_steps"])
            print(f"  the weight average of {len(summary['averaged_from'])} policies (gradient steps {steps})")
    return 0
