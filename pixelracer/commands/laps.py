"""`pixelracer laps`: the leaderboard of every scenario from the lap store, or its laps as CSV.

    pixelracer laps                                   # one leaderboard per scenario
    pixelracer laps --scenario monza --driver-kind policy --valid-only --since 2026-12-01
    pixelracer laps --json                            # the leaderboards as one JSON object
    pixelracer laps --csv laps.csv                    # every lap matching the filters, one a row

The store is $XDG_DATA_HOME/pixelracer/laps.sqlite (~/.local/share/pixelracer/laps.sqlite); --db
reads another. Each driver's best valid lap ranks it; drivers without a valid lap are listed last.
See docs/laps.md.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def add_parser(sub) -> None:
    from ..analysis.lapstore import DRIVER_KINDS
    p = sub.add_parser("laps", help="leaderboards from the lap store (filters, --json, --csv)", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--db", metavar="FILE", help="the lap store (default: the user's data folder)")
    p.add_argument("--scenario", help="only this scenario")
    p.add_argument("--driver-kind", choices=DRIVER_KINDS, help="only this kind of driver")
    p.add_argument("--valid-only", action="store_true", help="count valid laps only")
    p.add_argument("--since", metavar="DATE", help="only laps stored on or after DATE (ISO date or date-time, UTC)")
    p.add_argument("--until", metavar="DATE", help="only laps stored on or before DATE (a date includes its day)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", metavar="FILE", help="also write the laps matching the filters to FILE")
    p.set_defaults(func=run)


def filters_of(args: argparse.Namespace) -> dict[str, Any]:
    """The store's query filters from the command's options (only those given)."""
    given = {"scenario": args.scenario, "driver_kind": args.driver_kind, "valid": True if args.valid_only else None,
             "since": args.since, "until": args.until}
    return {k: v for k, v in given.items() if v is not None}


def run(args: argparse.Namespace) -> int:
    from ..analysis.lapstore import LapStore, default_db_path
    path = args.db or str(default_db_path())
    filters = filters_of(args)
    try:
        store = LapStore(path, create=False)
    except FileNotFoundError:
        if args.csv:
            raise FileNotFoundError(f"no lap store at {path}: no laps to write to {args.csv}") from None
        return _report_missing(path, args.json)
    with store:
        boards = store.leaderboards(**filters)
        total = store.count(**filters)
        if args.csv:
            written = store.export_csv(args.csv, **filters)
            print(f"wrote {written} laps to {args.csv}", file=sys.stderr if args.json else sys.stdout)
    if args.json:
        print(json.dumps({"db": path, "exists": True, "filters": filters, "laps": total,
                          "leaderboards": [b.to_dict() for b in boards]}, indent=2))
    elif not boards:
        print(f"no laps in {path}" + (f" matching {_describe(filters)}" if filters else ""))
    else:
        print("\n\n".join(_board_text(b) for b in boards))
    return 0


def _report_missing(path: str, as_json: bool) -> int:
    note = (f"no lap store at {path} yet: it is created when the first lap is stored "
            "(docs/laps.md); --db FILE reads another")
    if as_json:
        print(json.dumps({"db": path, "exists": False, "laps": 0, "leaderboards": [], "note": note}, indent=2))
    else:
        print(note)
    return 0


def _describe(filters: dict[str, Any]) -> str:
    return ", ".join(f"{k.replace('_', ' ')} {v}" if k != "valid" else "valid only" for k, v in filters.items())


def lap_time_text(seconds: float | None) -> str:
    """'1:49.202' for 109.202 s ('-' for None)."""
    if seconds is None:
        return "-"
    minutes, rest = divmod(float(seconds), 60.0)
    return f"{int(minutes)}:{rest:06.3f}" if minutes else f"{rest:.3f}"


def _driver_text(entry) -> str:
    if entry.checkpoint_sha256:
        return f"{entry.driver_name} [{entry.checkpoint_sha256[:8]}]"
    return entry.driver_name


def _board_text(board) -> str:
    """A leaderboard as a readable table with its course as the title."""
    header = ["rank", "driver", "kind", "best lap", "gap", "laps", "valid", "date"]
    rows = [[str(e.rank) if e.rank is not None else "-", _driver_text(e), e.driver_kind, lap_time_text(e.best_lap_s),
             "-" if e.gap_s is None else (f"+{e.gap_s:.3f}" if e.rank and e.rank > 1 else ""),
             str(e.laps), str(e.valid_laps), e.date.replace("T", " ").rstrip("Z")[:16]]
            for e in board.entries]
    right = {0, 3, 4, 5, 6}
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]

    def line(cells: list[str]) -> str:
        return "  ".join(c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths))).rstrip()

    return "\n".join([board.title, line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])
