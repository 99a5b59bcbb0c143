"""`Renderer`: the ego-camera view (with rear-view mirror) of a batch of cars on a track."""
from __future__ import annotations

import math

import numpy as np

from . import raster
from .camera import CameraMount, camera_bases, main_columns, mirror_layout
from .conditions import CONDITIONS, build_sky, get_condition, light_vector
from .scene import B_S1, Scene, get_scene

MIRROR_MODES = ("on", "masked", "off")
MIN_SIZE, MAX_SIZE = 8, 4096
_TERRAIN_CODE = {"countryside": 0, "parkland": 1, "city": 2}


def _parse_size(size) -> tuple[int, int]:
    allowed = f"an int or (height, width) with each in [{MIN_SIZE}, {MAX_SIZE}]"
    if isinstance(size, (bool, np.bool_)):
        raise ValueError(f"impossible image size {size!r}; allowed: {allowed}")
    if isinstance(size, (int, np.integer)):
        h = w = int(size)
    else:
        try:
            h, w = (int(v) for v in size)
            if any(isinstance(v, bool) or float(v) != int(v) for v in size):
                raise ValueError
        except (TypeError, ValueError):
            raise ValueError(f"impossible image size {size!r}; allowed: {allowed}") from None
    if not (MIN_SIZE <= h <= MAX_SIZE and MIN_SIZE <= w <= MAX_SIZE):
        raise ValueError(f"impossible image size {size!r}; allowed: {allowed}")
    return h, w


class Renderer:
    """Renders what a driver sees from each car: uint8 RGB images (N, H, W, 3).

    Args:
        track: a `pixelracer.sim.Track` or a track name.
        condition: a key of `CONDITIONS` (time of day and weather).
        size: image size, an int for square images or (height, width); 64 by default.
        mirror: 'on' (rear-view mirror notch at the top centre), 'masked' (notch painted black, the
            paper's ablation) or 'off' (no notch).
        seed: varies the procedural scenery (tree heights, building colours, clouds).
        mount: camera position and fields of view (see `CameraMount`).
        max_distance: draw distance in metres.
    """

    def __init__(self, track, condition: str = "day_clear", size=64, mirror: str = "on", seed: int = 0,
                 mount: CameraMount | None = None, max_distance: float = 2000.0):
        if isinstance(track, str):
            from ..sim.track import load_track
            track = load_track(track)
        self.track = track
        self.condition_name = condition
        self.condition = get_condition(condition)
        self.height, self.width = _parse_size(size)
        if mirror not in MIRROR_MODES:
            raise ValueError(f"unknown mirror mode {mirror!r}; allowed: {', '.join(MIRROR_MODES)}")
        self.mirror = mirror
        self.seed = int(seed)
        self.mount = mount or CameraMount()
        self.scene: Scene = get_scene(track, self.seed)
        h, w = self.height, self.width
        m = self.mount
        alpha = math.radians(m.hfov_deg) / w
        # sky panorama sampled a little finer than a pixel
        n_az = int(min(2048, max(1024, 3.0 * 360.0 / math.degrees(alpha))))
        fy = (h / 2) / math.tan(math.radians(m.vfov_deg) / 2)
        n_el = int(min(640, max(128, 1.5 * 2.4 * fy)))
        self._sky = np.ascontiguousarray(build_sky(self.condition, self.scene.skyline, n_az, n_el, self.seed).transpose(1, 0, 2))
        self._light = light_vector(self.condition)
        terrain = _TERRAIN_CODE.get(self.scene.terrain, 0)
        self._prm = np.array([alpha, max_distance, 0.3, 1.0, 3.5, 0.004, terrain, self.seed], dtype=np.float64)
        self._prm_mirror = self._prm.copy()
        self._prm_mirror[raster.P_HEADON] = 0.0
        # the mirror is a few rows around the horizon: a shorter draw distance, coarser far steps
        self._prm_mirror[raster.P_TMAX] = min(max_distance, 800.0)
        self._prm_mirror[raster.P_KMAX] = 0.4
        mask, rows, glass = mirror_layout(h, w, m)
        if mirror == "off":
            self._cols = main_columns(h, w, m, None)
            self._overlay = np.zeros((0, 0), np.uint8)
        else:
            self._cols = main_columns(h, w, m, rows)
            ov = np.zeros((h, w), np.uint8)
            if mirror == "on":
                ov[mask == 1] = 1
            else:
                ov[mask > 0] = 3
            self._overlay = ov
        self._mirror_cols = glass
        self._mirror_alpha = math.radians(m.mirror_hfov_deg) / max(1, len(glass))
        self._prm_mirror[raster.P_ALPHA] = self._mirror_alpha
        self.notch_mask = mask > 0 if mirror != "off" else np.zeros((h, w), bool)
        sc = self.scene
        self._box_s0 = np.ascontiguousarray(sc.boxes[:, 0]) if len(sc.boxes) else np.zeros(0)
        self._box_s1 = np.ascontiguousarray(sc.boxes[sc.box_by_s1, B_S1]) if len(sc.boxes) else np.zeros(0)
        self._empty = np.zeros((0, 0), np.uint8)
        edges = np.arange(len(sc.table) + 2) * sc.ds
        self._cum0 = np.searchsorted(self._box_s0, edges, side="left").astype(np.int64)
        self._cum1 = np.searchsorted(self._box_s1, edges, side="left").astype(np.int64)

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.height, self.width, 3

    def render(self, x, y, z, yaw, pitch, roll, out: np.ndarray | None = None) -> np.ndarray:
        """Images (N, H, W, 3) uint8 of cars at reference points (x, y, z) (m, world frame, ground
        level under the car centre) with yaw (rad, counter-clockwise from east), pitch (rad,
        nose up) and roll (rad, left side up); all float64 arrays of shape (N,)."""
        arrs = [np.ascontiguousarray(np.atleast_1d(np.asarray(v, dtype=np.float64))) for v in (x, y, z, yaw, pitch, roll)]
        nc = arrs[0].shape[0]
        if any(a.shape != (nc,) for a in arrs):
            raise ValueError("x, y, z, yaw, pitch and roll must be 1-D arrays of the same length")
        if out is None:
            out = np.empty((nc, self.height, self.width, 3), np.uint8)
        m = self.mount
        cams = np.empty((nc, 12))
        camera_bases(*arrs, m.position[0], m.position[1], m.position[2], math.radians(m.pitch_deg), False, cams)
        sc = self.scene
        raster.render_view(out, cams, self._cols, sc.grid, sc.gmeta, sc.cgrid, sc.cmeta, sc.table, sc.ds, sc.length, sc.boxes,
                           self._box_s0, sc.box_by_s1, self._box_s1, self._cum0, self._cum1, self._sky, self._light, self._prm, self._overlay)
        if self.mirror == "on" and len(self._mirror_cols):
            mc = np.empty((nc, 12))
            camera_bases(*arrs, m.mirror_position[0], m.mirror_position[1], m.mirror_position[2],
                         math.radians(m.mirror_pitch_deg), True, mc)
            raster.render_view(out, mc, self._mirror_cols, sc.grid, sc.gmeta, sc.cgrid, sc.cmeta, sc.table, sc.ds, sc.length, sc.boxes,
                               self._box_s0, sc.box_by_s1, self._box_s1, self._cum0, self._cum1, self._sky, self._light, self._prm_mirror,
                               self._empty)
        return out

    def pose_at(self, s, offset=0.0, heading_offset=0.0):
        """(x, y, z, yaw, pitch, roll) arrays of cars standing on the track at arc length s,
        lateral offset (m, + left) and heading offset (rad) from the centre line's direction."""
        s = np.atleast_1d(np.asarray(s, dtype=np.float64))
        off = np.broadcast_to(np.asarray(offset, dtype=np.float64), s.shape)
        hoff = np.broadcast_to(np.asarray(heading_offset, dtype=np.float64), s.shape)
        s, off, hoff = np.broadcast_arrays(s, off, hoff)
        tr = self.track
        p = tr.to_world(s, off)
        yaw = tr.heading(s) + hoff
        slope = tr.slope(s)
        bank = tr.banking(s)
        pitch = np.arctan(slope * np.cos(hoff) - np.tan(bank) * np.sin(hoff))
        roll = np.arctan(np.tan(bank) * np.cos(hoff) + slope * np.sin(hoff))
        return p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy(), yaw, pitch, roll

    def render_at(self, s, offset=0.0, heading_offset=0.0) -> np.ndarray:
        """Images (N, H, W, 3) of cars on the track (see `pose_at`); N = 1 for scalar arguments."""
        return self.render(*self.pose_at(s, offset, heading_offset))


__all__ = ["Renderer", "CONDITIONS", "MIRROR_MODES"]
