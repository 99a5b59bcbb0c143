"""Facts about the machine a figure was measured on (named in every benchmark result and stored lap)."""
from __future__ import annotations

import functools
import platform


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what `platform` knows (often only the architecture).

    Benchmark figures of this project's machines differ 3-4x between CPU models, so every result names it.
    """
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown"
