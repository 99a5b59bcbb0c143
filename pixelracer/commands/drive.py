"""`pixelracer drive`: drive a car yourself, in a window, every lap timed and stored in the lap store.

    pixelracer drive --scenario monza --name alice              # keyboard (and a gamepad when one is connected)
    pixelracer drive --scenario spa --car porsche_959 --input gamepad
    pixelracer drive --scenario none --track oval --car alfa_romeo_4c --tyre sport_medium
    pixelracer drive --scenario monza --input autopilot         # watch the built-in AI drive the same loop
    pixelracer drive --headless --input autopilot --speedup 0 --laps 1 --screenshot drive.png   # no window

Keys: arrows or WASD drive, P pause (the drive starts paused), R back to the start, Esc or Q quit,
F12 screenshot. Gamepad: left stick steers, right trigger throttle, left trigger brake, Start
pauses, Back restarts. The car starts rolling 300 m before the line (the flying start every driver
gets); laps run back to back and each completed lap is stored with its trajectory (driver kind
`human`, --name). `pixelracer laps` shows the leaderboard. See docs/drive.md.
"""
from __future__ import annotations

import argparse
import getpass
import json
import sys

from .options import finite_float, positive_float

INTERACTIVE = ("auto", "keyboard", "gamepad")


def add_parser(sub) -> None:
    from ..drive.inputs import INPUT_SOURCES
    p = sub.add_parser("drive", help="drive yourself: window, HUD, keyboard/gamepad; laps go to the lap store",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="monza", help="scenario (monza, tokyo, spa), or 'none' with --track, --car, --tyre")
    p.add_argument("--track", help="another track")
    p.add_argument("--car", help="another car")
    p.add_argument("--tyre", help="another tyre compound")
    p.add_argument("--condition", help="another time of day / weather")
    p.add_argument("--name", help="who drives (stored with every lap; default: your user name)")
    p.add_argument("--db", metavar="FILE", help="the lap store (default: the user's data folder)")
    p.add_argument("--no-store", action="store_true", help="do not store the laps")
    p.add_argument("--input", default="auto", choices=tuple(INPUT_SOURCES),
                   help="auto (keyboard, plus a gamepad when connected), keyboard, gamepad, or autopilot (the built-in AI)")
    p.add_argument("--view", type=int, default=256, help="ego camera resolution in pixels (64-1024; default 256)")
    p.add_argument("--scale", type=int, default=2, help="window size as a multiple of --view (default 2)")
    p.add_argument("--fps", type=int, default=30, choices=(10, 20, 30, 60), help="pictures a second (default 30)")
    p.add_argument("--speedup", type=finite_float, default=1.0,
                   help="simulated seconds per wall-clock second (1: real time; 0: as fast as it goes)")
    p.add_argument("--laps", type=int, help="stop after this many completed laps")
    p.add_argument("--max-seconds", type=positive_float, help="stop after this many simulated seconds")
    p.add_argument("--headless", action="store_true", help="no window (SDL's dummy video driver); needs a scripted --input")
    p.add_argument("--screenshot", metavar="FILE.png",
                   help="save the window as an image (at --screenshot-at, else at the end)")
    p.add_argument("--screenshot-at", type=positive_float, metavar="S", help="simulated seconds into the drive")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(func=run)


def check_args(args: argparse.Namespace) -> None:
    """Reject impossible options before anything is built (one line each)."""
    if args.speedup < 0:
        raise ValueError(f"--speedup must be >= 0 (0: unthrottled), got {args.speedup}")
    if args.laps is not None and args.laps < 1:
        raise ValueError(f"--laps must be >= 1, got {args.laps}")
    if args.headless and args.input in INTERACTIVE:
        raise ValueError(f"--headless has no keyboard or gamepad to read: use a scripted input (--input autopilot), "
                         f"not --input {args.input}")
    if args.no_store and args.db:
        raise ValueError("--db and --no-store contradict each other")


def driver_name(args: argparse.Namespace) -> str:
    """--name, else the user's login name, else 'driver'."""
    if args.name and args.name.strip():
        return args.name.strip()
    try:
        return getpass.getuser() or "driver"
    except (KeyError, OSError):
        return "driver"


def run(args: argparse.Namespace) -> int:
    check_args(args)
    from ..drive.window import PygameDisplay, check_display, require_pygame
    require_pygame()
    check_display(args.headless)
    from ..drive.session import DriveTask
    from ..reference.summary import task_reference
    scenario = None if (args.scenario or "").lower() in ("", "none") else args.scenario
    task = DriveTask.resolve(scenario, args.track, args.car, args.tyre, args.condition)
    ref = task_reference(task.scenario, task.track, task.car, task.tyre)
    display = PygameDisplay(ref.track, task.condition, view=args.view, scale=args.scale,
                            title=f"pixelracer drive - {task.title}")
    try:
        return _drive(args, task, ref, display)
    finally:
        display.close()


def _drive(args: argparse.Namespace, task, ref, display) -> int:
    """Build the input, the session and the loop; drive; report."""
    from ..analysis.recording import DriverInfo
    from ..drive.inputs import InputContext, make_input
    from ..drive.session import FRAMES_PER_VIEW, DriveLoop, DriveSession, Pacer
    from ..env.observation import proprio_names
    source = make_input(args.input, InputContext(reference=ref, scenario=task.scenario, proprio_names=proprio_names()))
    driver = DriverInfo.human(driver_name(args)) if source.human else DriverInfo.builtin()
    session = DriveSession(task, driver, db=args.db, store=not args.no_store, reference=ref,
                           frames_per_view=FRAMES_PER_VIEW[args.fps], meta={"input": source.name, "via": "drive"})

    def on_lap(lap) -> None:
        if not args.json:
            print(session.message, flush=True)

    loop = DriveLoop(session, source, display=display, pacer=Pacer(args.speedup), laps=args.laps,
                     max_s=args.max_seconds, start_paused=args.input in INTERACTIVE, screenshot=args.screenshot,
                     screenshot_at_s=args.screenshot_at, on_lap=on_lap)
    try:
        result = loop.run()
    except KeyboardInterrupt:
        result = None
    finally:
        session.close()
    return _report(args, session, driver, result)


def _report(args, session, driver, result) -> int:
    from ..analysis.lapstore import default_db_path
    laps = session.laps
    db = None if args.no_store else str(args.db or default_db_path())
    valid = [lap.time_s for lap in laps if lap.valid]
    if args.json:
        print(json.dumps({"task": session.task.as_dict(), "driver": {"kind": driver.kind, "name": driver.name},
                          "reason": result.reason if result else "interrupted",
                          "laps": [lap.__dict__ for lap in laps], "best_lap_s": min(valid) if valid else None,
                          "db": db, "stored": sum(lap.stored_id is not None for lap in laps),
                          "unsaved": len(session.unsaved), "sim_s": result.sim_s if result else None,
                          "wall_s": result.wall_s if result else None,
                          "screenshot": result.screenshot if result else None}, indent=2))
        return 0
    from ..drive.session import lap_text
    best = f", best {lap_text(min(valid))}" if valid else ""
    where = f"; stored in {db} (pixelracer laps{' --db ' + args.db if args.db else ''})" if db and laps else ""
    print(f"{driver.name}: {len(laps)} laps, {len(valid)} valid{best}{where}")
    if session.unsaved:
        print(f"warning: {len(session.unsaved)} laps could not be stored", file=sys.stderr)
    if result and result.screenshot:
        print(f"screenshot: {result.screenshot}")
    return 0
