"""Solve the racing line of every shipped track with every shipped car and write the package's store.

    python tools/solve_lines.py              # (re)write pixelracer/reference/data/solved_lines.npz
    python tools/solve_lines.py --check      # exit 1 if the store lacks a line or disagrees with a solve here

The solves run with OpenBLAS's Haswell kernels (`OPENBLAS_CORETYPE=Haswell`, set here before NumPy
loads, on x86-64), the kernels behind every figure published before the store existed; then every
machine drives those lines (pixelracer/reference/solved_lines.py says why). Run it after a change to
a shipped track, car width, the line's defaults or its solver (then bump `SOLVER_VERSION`).
"""
from __future__ import annotations

import os
import platform
import sys

if platform.machine() in ("x86_64", "AMD64") and os.environ.get("OPENBLAS_CORETYPE") != "Haswell":
    os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, "OPENBLAS_CORETYPE": "Haswell"})

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from pixelracer.reference.racing_line import DEFAULT_ITERATIONS, line_problem, solve_min_curvature  # noqa: E402
from pixelracer.reference.solved_lines import STORE_PATH, load_store, solver_key, write_store  # noqa: E402
from pixelracer.sim import load_car, load_track  # noqa: E402
from pixelracer.sim.car import car_names  # noqa: E402
from pixelracer.sim.track import track_names  # noqa: E402

CHECK_TOL_M = 1e-4   # a solve on other BLAS kernels moves the offsets by micrometres, not more


def shipped_problems():
    """(label, key, c, nrm, lo, hi) of every shipped track with every shipped car's width (deduplicated)."""
    seen = set()
    for track_name in track_names():
        track = load_track(track_name)
        for car_name in car_names():
            width = float(load_car(car_name).params[8])
            _, c, nrm, lo, hi = line_problem(track, width)
            key = solver_key(c, nrm, lo, hi, DEFAULT_ITERATIONS)
            if key not in seen:
                seen.add(key)
                yield f"{track_name} / {car_name} ({width:.3f} m)", key, c, nrm, lo, hi


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="compare the store with solves here; write nothing")
    ap.add_argument("--out", default=STORE_PATH, help="the store to write or check (default: the package's)")
    args = ap.parse_args(argv)
    store = load_store(args.out)
    entries, problems = {}, 0
    for label, key, c, nrm, lo, hi in shipped_problems():
        t0 = time.perf_counter()
        n = solve_min_curvature(c, nrm, lo, hi, DEFAULT_ITERATIONS)
        note = ""
        if args.check:
            stored = store.get(key)
            if stored is None:
                problems += 1
                note = "MISSING from the store"
            else:
                gap = float(np.max(np.abs(stored - n)))
                problems += gap > CHECK_TOL_M
                note = f"max |stored - solved| {gap:.2e} m" + (" TOO FAR" if gap > CHECK_TOL_M else "")
        entries[key] = n
        print(f"{label:55s} {len(n):5d} stations  {time.perf_counter() - t0:5.1f} s  {note}", flush=True)
    if args.check:
        print(f"{problems} problem(s) in {args.out}")
        return 1 if problems else 0
    write_store(entries, args.out)
    print(f"wrote {len(entries)} lines to {args.out} (OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
