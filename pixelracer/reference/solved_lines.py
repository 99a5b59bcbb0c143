"""Solved racing-line offsets shipped with the package, so that the line is the same on every CPU.

The minimum-curvature solve (`racing_line.solve_min_curvature`) is iterative and runs on OpenBLAS,
whose kernels are chosen by CPU and round differently: the line's offsets then differ by up to a
few micrometres between, say, an AVX2 and an AVX-512 machine. The built-in AI steers and brakes on
the line with threshold rules and learns its speed margins from incidents in practice runs, so those
micrometres became another AI lap: Tokyo's best lap was 85.721 s with OpenBLAS's Haswell kernels and
83.383 s with its AVX-512 kernels (docs/reference.md, 'The built-in AI and the CPU').

The store maps a digest of the solver's exact inputs (centre-line points, normals, bounds, iteration
count and `SOLVER_VERSION`) to the offsets solved once with OpenBLAS's Haswell kernels
(`tools/solve_lines.py`). The inputs come from the track's own arithmetic, which measured bit-identical
across those kernels, so a shipped track with a shipped car finds its line here and every machine
drives the same line; any other problem (an imported track, another margin) is solved as before.

    >>> from pixelracer.reference.solved_lines import stored_offsets
    >>> stored_offsets(c, nrm, lo, hi, iterations)      # np.ndarray, or None when not in the store
"""
from __future__ import annotations

import functools
import hashlib
import os

import numpy as np

# bump when solve_min_curvature's algorithm changes, then rerun tools/solve_lines.py
SOLVER_VERSION = "gauss-newton-box-qp-1"
STORE_PATH = os.path.join(os.path.dirname(__file__), "data", "solved_lines.npz")
KEY_PREFIX = "k"


def solver_key(c: np.ndarray, nrm: np.ndarray, lo: np.ndarray, hi: np.ndarray, iterations: int) -> str:
    """A digest of the minimum-curvature problem's exact inputs (the store's key)."""
    digest = hashlib.sha256(SOLVER_VERSION.encode())
    digest.update(str(int(iterations)).encode())
    for a in (c, nrm, lo, hi):
        a = np.ascontiguousarray(a, dtype="<f8")
        digest.update(str(a.shape).encode())
        digest.update(a.tobytes())
    return KEY_PREFIX + digest.hexdigest()[:32]


@functools.lru_cache(maxsize=None)
def load_store(path: str = STORE_PATH) -> dict[str, np.ndarray]:
    """{key: offsets} of the store at `path` ({} when there is none); read once per process."""
    if not os.path.isfile(path):
        return {}
    with np.load(path) as z:
        return {k: z[k] for k in z.files if k.startswith(KEY_PREFIX)}


def stored_offsets(c: np.ndarray, nrm: np.ndarray, lo: np.ndarray, hi: np.ndarray, iterations: int,
                   path: str = STORE_PATH) -> np.ndarray | None:
    """The shipped solution of this exact problem (a copy), or None when the store does not hold it."""
    found = load_store(path).get(solver_key(c, nrm, lo, hi, iterations))
    if found is None or found.shape != (len(c),):
        return None
    return found.copy()


def write_store(entries: dict[str, np.ndarray], path: str = STORE_PATH) -> None:
    """Write {key: offsets} to `path` atomically (a temporary file, then a rename)."""
    bad = [k for k in entries if not k.startswith(KEY_PREFIX)]
    if bad:
        raise ValueError(f"store keys must come from solver_key (start with {KEY_PREFIX!r}), got {bad[:3]}")
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = path + ".tmp.npz"
    np.savez_compressed(tmp, **{k: np.asarray(v, dtype=np.float64) for k, v in entries.items()})
    os.replace(tmp, path)
    load_store.cache_clear()


__all__ = ["SOLVER_VERSION", "STORE_PATH", "solver_key", "load_store", "stored_offsets", "write_store"]
