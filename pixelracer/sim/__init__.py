"""The simulator layer: tracks, cars, tyres and the batched vehicle dynamics (numba).

Knows nothing of RL. Main entry points:

- `load_track(name) -> Track`, `track_names()`
- `load_car(name) -> Car`, `car_names()`; `load_tyre(name) -> Tyre`, `tyre_names()`
- `World(track, car, tyre, num_cars)`: N cars advanced together, deterministic.
"""
from .car import Car, Tyre, car_names, load_car, load_tyre, tyre_names
from .errors import DataFileError, UnknownNameError
from .track import Track, load_track, track_names
from .world import FRAMES_PER_STEP, LapRecord, World

__all__ = ["Car", "Tyre", "Track", "World", "LapRecord", "DataFileError", "UnknownNameError", "FRAMES_PER_STEP",
           "car_names", "load_car", "load_tyre", "tyre_names", "load_track", "track_names"]
