"""Ego-camera rendering: the 64x64 'normal view' with rear-view mirror (see docs/render.md).

    from pixelracer.render import Renderer
    r = Renderer(track, condition="day_clear", size=64, mirror="on")
    images = r.render(x, y, z, yaw, pitch, roll)      # (N, 64, 64, 3) uint8
    images = r.render_at(s=1100.0, offset=0.0)        # from track coordinates

Headless and CPU-only (numpy + numba).
"""
from .camera import CameraMount
from .conditions import CONDITIONS, Condition
from .renderer import MIRROR_MODES, Renderer

__all__ = ["Renderer", "CONDITIONS", "Condition", "CameraMount", "MIRROR_MODES"]
