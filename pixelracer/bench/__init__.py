"""Benchmarks run by `pixelracer bench NAME`: each module has `run(args) -> dict` and `add_arguments(parser)`.

Register a new benchmark by adding its module name to BENCHMARKS.
"""
BENCHMARKS = {
    "sim": "pixelracer.bench.sim",
    "render": "pixelracer.bench.render",
    "env": "pixelracer.bench.env",
    "learner": "pixelracer.bench.learner",
    "distributed": "pixelracer.bench.distributed",
}
