"""The shipped racing-line store: every shipped track and car is in it, lines come from it, and the
built-in AI then drives the published laps on any CPU (pixelracer/reference/solved_lines.py)."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from pixelracer.reference.racing_line import (DEFAULT_ITERATIONS, line_inside_limits, line_problem,
                                              min_curvature_line)
from pixelracer.reference.solved_lines import load_store, solver_key, stored_offsets, write_store
from pixelracer.sim import car_names, load_car, load_track, track_names

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PUBLISHED = os.path.join(ROOT, "benchmarks", "reference", "reference_results.json")


def _width(car: str) -> float:
    return float(load_car(car).params[8])


def test_the_store_holds_every_shipped_track_with_every_shipped_car():
    store = load_store()
    missing = []
    for track_name in track_names():
        track = load_track(track_name)
        for car in car_names():
            _, c, nrm, lo, hi = line_problem(track, _width(car))
            key = solver_key(c, nrm, lo, hi, DEFAULT_ITERATIONS)
            if key not in store or store[key].shape != (len(c),):
                missing.append(f"{track_name}/{car}")
    assert not missing, f"not in the store (rerun `python tools/solve_lines.py`): {missing}"


def test_a_shipped_line_comes_from_the_store_and_agrees_with_a_solve_here():
    oval, width = load_track("oval"), _width("alfa_romeo_4c")
    _, c, nrm, lo, hi = line_problem(oval, width)
    stored = stored_offsets(c, nrm, lo, hi, DEFAULT_ITERATIONS)
    line = min_curvature_line(oval, width)
    solved = min_curvature_line(oval, width, use_store=False)
    assert stored is not None and np.array_equal(line.n, stored)
    assert np.max(np.abs(solved.n - line.n)) < 1e-4          # BLAS kernels move it by micrometres
    assert line_inside_limits(oval, line, 0.5 * width)


def test_a_problem_not_in_the_store_is_solved():
    oval = load_track("oval")
    _, c, nrm, lo, hi = line_problem(oval, 1.8, margin=0.45)
    assert stored_offsets(c, nrm, lo, hi, DEFAULT_ITERATIONS) is None
    line = min_curvature_line(oval, 1.8, margin=0.45)
    assert np.all(line.n >= lo - 1e-9) and np.all(line.n <= hi + 1e-9)


def test_the_key_changes_with_every_input():
    oval = load_track("oval")
    _, c, nrm, lo, hi = line_problem(oval, 1.8)
    base = solver_key(c, nrm, lo, hi, 6)
    nudged = lo.copy()
    nudged[5] = np.nextafter(nudged[5], 0.0)                  # one ulp in one bound
    assert len({base, solver_key(c, nrm, nudged, hi, 6), solver_key(c, nrm, lo, hi, 7),
                solver_key(c[::-1].copy(), nrm, lo, hi, 6)}) == 4


def test_write_store_round_trips_and_refuses_foreign_keys(tmp_path):
    path = str(tmp_path / "lines.npz")
    assert load_store(path) == {}
    write_store({"kabc": np.arange(4.0)}, path)
    assert list(load_store(path)) == ["kabc"] and np.array_equal(load_store(path)["kabc"], np.arange(4.0))
    assert not [p for p in os.listdir(tmp_path) if "tmp" in p]
    with pytest.raises(ValueError, match="solver_key"):
        write_store({"monza": np.zeros(3)}, path)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["monza", "tokyo", "spa"])
def test_the_builtin_ai_drives_the_published_laps(scenario):
    """The published AI laps (benchmarks/reference/reference_results.json) on whatever CPU runs this:
    without the store, an AVX-512 machine drove Tokyo's best in 83.383 s, not 85.721 s."""
    from pixelracer.reference.summary import reference_summary
    with open(PUBLISHED) as f:
        published = json.load(f)["results"][scenario]
    out, _ = reference_summary(scenario)
    assert out["reference_lap_s"] == published["reference_lap_s"]
    assert out["builtin_ai_laps_s"] == published["builtin_ai_laps_s"]
