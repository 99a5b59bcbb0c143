"""`pixelracer export`: a policy-only copy of a training checkpoint (a few MB, for sharing or shipping).

    pixelracer export --checkpoint runs/x/last.pt --out policies/monza_vision.pt

Keeps the actor and the averaged actor with everything needed to drive them (agent and env configs,
observation shapes), not the critics, optimisers or replay; `pixelracer eval --checkpoint` and
`pixelracer video --checkpoint` load the result as they load any checkpoint. `--with-critics` keeps
the critics and target critics too (a teacher file, a few MB more): `pixelracer train --teacher FILE`
starts a student from it without the teacher's run folder.
"""
from __future__ import annotations

import argparse
import json


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write a policy-only copy of a checkpoint (actor weights and config)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", required=True, help="a training checkpoint (last.pt, best.pt)")
    p.add_argument("--out", required=True, help="the policy file to write (.pt)")
    p.add_argument("--with-critics", action="store_true",
                   help="keep the critics and target critics too (a teacher file for `train --teacher`)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..train.checkpoint import export_policy
    if not args.out.endswith(".pt"):
        raise ValueError(f"--out {args.out!r}: a policy file ends in .pt")
    summary = export_policy(args.checkpoint, args.out, with_critics=args.with_critics)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"wrote {summary['checkpoint']} ({summary['bytes'] / 1e6:.1f} MB: {', '.join(summary['kept'])}; "
              f"{summary['grad_steps']} gradient steps)")
    return 0
