"""Paired timing of renderer kernel variants against the shipped one (for work on render speed).

    python benchmarks/render_variants/render_variants.py [--probe latency] [--probe throughput] [--file NAME=PATH ...]

Each variant is a copy of `pixelracer/render/raster.py`: either an edited file (`--file`) or the
shipped file with a probe inserted (`--probe`). All variants render the same 8 sets of 16 cars
spread around the track, one call at a time, alternating between variants round by round, so slow
phases of a shared machine hit all of them alike; a variant's figure is 128 frames over the sum of
its fastest call per pose set (`best`) or of its 25th-percentile calls (`p25`). It also reports
how many march samples a frame takes and how far the images differ from the shipped kernel's.

Probes (they leave the images unchanged):
* `latency`: 15 dependent divisions on the chain from one march sample to the next (the step
  length); if the march's serial chain sets the pace, each sample gets slower by their full
  latency (about 270 cycles).
* `throughput`: the same 15 divisions, off that chain; they cost only their throughput if the
  core has spare issue slots.

Run it pinned to one core (`taskset -c 0`); prints one JSON object per variant.
"""
from __future__ import annotations

import argparse
import importlib
import json
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "pixelracer" / "render" / "raster.py"
STEP_END = ("                t_p = t\n                s_p, n_p, h_p, ok_p = s, n, h, ok\n"
            "                row_p = row\n                t += dtn\n")
PROBES = {
    "latency": STEP_END.replace("                t += dtn\n", "                zz = dtn\n"
                                "                for _q in range(15):\n"
                                "                    zz = 1.0 / (zz + 1.0) + dtn\n"
                                "                t += dtn + 1e-30 * zz\n"),
    "throughput": STEP_END + ("                zz = 0.0\n                for _q in range(15):\n"
                              "                    zz += 1.0 / (_q + 1.0 + dtn)\n"
                              "                pc_r += 1e-30 * zz\n"),
}
LOOP_HEAD = "            while t < tmax:\n"


def _absolute_imports(src: str) -> str:
    return src.replace("from .conditions", "from pixelracer.render.conditions").replace(
        "from .scene", "from pixelracer.render.scene")


def _module(name: str, src: str, where: pathlib.Path):
    path = where / f"raster_variant_{name}.py"
    if not path.exists() or path.read_text() != src:
        path.write_text(src)
    return importlib.import_module(path.stem)


def _variants(args) -> dict[str, str]:
    shipped = _absolute_imports(SHIPPED.read_text())
    out = {"shipped": shipped}
    for probe in args.probe:
        if shipped.count(STEP_END) != 1:
            sys.exit("render_variants: the march step in raster.py changed; update STEP_END")
        out[f"probe_{probe}"] = shipped.replace(STEP_END, PROBES[probe])
    for spec in args.file:
        name, _, path = spec.partition("=")
        if not name.isidentifier() or not path:
            sys.exit(f"render_variants: --file wants NAME=PATH with NAME an identifier, got {spec!r}")
        out[name] = _absolute_imports(pathlib.Path(path).read_text())
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--track", default="spa")
    p.add_argument("--condition", default="day_cloudy")
    p.add_argument("--rounds", type=int, default=40, help="timed calls per pose set and variant")
    p.add_argument("--probe", action="append", default=[], choices=sorted(PROBES))
    p.add_argument("--file", action="append", default=[], metavar="NAME=PATH",
                   help="an edited copy of pixelracer/render/raster.py")
    p.add_argument("--cache", default=str(pathlib.Path(tempfile.gettempdir()) / "pixelracer_render_variants"),
                   help="where the variant modules (and their numba caches) are written")
    args = p.parse_args()
    where = pathlib.Path(args.cache)
    where.mkdir(parents=True, exist_ok=True)
    sys.path.insert(0, str(where))
    sources = _variants(args)
    mods = {n: _module(n, src, where) for n, src in sources.items()}
    counting = {n: _module(f"{n}_count", src.replace(LOOP_HEAD, LOOP_HEAD + "                prm[8] += 1.0\n", 1), where)
                for n, src in sources.items()}

    import pixelracer.render.renderer as renderer_module
    from pixelracer.render import Renderer
    from pixelracer.sim.track import load_track
    track = load_track(args.track)
    r = Renderer(track, condition=args.condition, size=64, mirror="on")
    rng = np.random.default_rng(0)
    poses = []
    for _ in range(8):
        s = rng.uniform(0, track.length, 16)
        poses.append(r.pose_at(s, rng.uniform(-4, 4, 16), rng.uniform(-0.1, 0.1, 16)))
    buf = np.empty((16, 64, 64, 3), np.uint8)
    images, samples = {}, {}
    prm, prm_mirror = r._prm, r._prm_mirror
    r._prm, r._prm_mirror = np.append(prm, 0.0), np.append(prm_mirror, 0.0)
    for n in mods:
        renderer_module.raster = counting[n]
        r._prm[8] = r._prm_mirror[8] = 0.0
        images[n] = np.concatenate([r.render(*q).copy() for q in poses])
        samples[n] = (r._prm[8] / 128, r._prm_mirror[8] / 128)
    r._prm, r._prm_mirror = prm, prm_mirror
    times = {n: np.full((args.rounds, len(poses)), np.inf) for n in mods}
    for rd in range(args.rounds):
        for n, m in mods.items():
            renderer_module.raster = m
            for q, pose in enumerate(poses):
                t0 = time.perf_counter()
                r.render(*pose, out=buf)
                times[n][rd, q] = time.perf_counter() - t0
    frames = 16 * len(poses)
    from pixelracer.commands.bench import machine_info
    machine = machine_info()
    for n in mods:
        diff = np.abs(images[n].astype(np.int16) - images["shipped"])
        print(json.dumps({
            "variant": n,
            "best_frames_per_s": round(frames / times[n].min(0).sum(), 1),
            "p25_frames_per_s": round(frames / np.percentile(times[n], 25, axis=0).sum(), 1),
            "samples_per_frame": {"main": round(samples[n][0], 1), "mirror": round(samples[n][1], 1)},
            "max_pixel_diff": int(diff.max()),
            "pixels_changed": round(float((diff > 0).any(-1).mean()), 5),
            "track": track.name, "date": time.strftime("%Y-%m-%d"), "machine": machine,
        }))


if __name__ == "__main__":
    main()
