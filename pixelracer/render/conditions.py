"""Visual conditions (time of day and weather) and the sky panorama they produce.

A `Condition` fixes the sun (direction and colour), the sky and ambient light, the clouds, the
haze (distance fog), and the artificial lights (headlights, street lamps, lit windows). The
renderer turns it into a small light-parameter vector for the kernels and a pre-filtered sky
panorama indexed by azimuth and tan(elevation), so the sky costs one bilinear lookup per pixel.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates


@dataclass(frozen=True)
class Condition:
    """Lighting and weather of a scene (colours are display RGB in [0, 1]).

    Attributes:
        sun_elevation_deg, sun_azimuth_deg: sun direction (azimuth counter-clockwise from east).
        sun_color: colour (and strength) of direct sunlight.
        ambient: colour of sky light on upward-facing surfaces.
        zenith, horizon: sky colours straight up and at the horizon.
        clouds: cloud cover in [0, 1]; cloud_color: their lit colour.
        fog_m: distance (m) over which haze reaches 63 %; fog_color defaults to the horizon.
        headlights: strength of the car's headlights (0 = off).
        lamps: strength of street and tunnel lamps (0 = off, tunnels always get >= 0.6).
        windows: strength of lit windows and skyline lights.
        stars: whether to dot the night sky.
    """

    sun_elevation_deg: float
    sun_azimuth_deg: float
    sun_color: tuple[float, float, float]
    ambient: tuple[float, float, float]
    zenith: tuple[float, float, float]
    horizon: tuple[float, float, float]
    clouds: float = 0.2
    cloud_color: tuple[float, float, float] = (0.95, 0.95, 0.97)
    fog_m: float = 2500.0
    fog_color: tuple[float, float, float] | None = None
    headlights: float = 0.0
    lamps: float = 0.0
    windows: float = 0.0
    stars: bool = False


CONDITIONS: dict[str, Condition] = {
    # Monza: bright clear afternoon
    "day_clear": Condition(52.0, 210.0, (0.62, 0.60, 0.55), (0.48, 0.50, 0.55), (0.24, 0.44, 0.80),
                           (0.70, 0.80, 0.92), clouds=0.15, fog_m=3000.0),
    # Spa: overcast, soft light, greyer haze
    "day_cloudy": Condition(40.0, 160.0, (0.22, 0.22, 0.22), (0.72, 0.73, 0.76), (0.55, 0.58, 0.63),
                            (0.78, 0.80, 0.82), clouds=0.85, cloud_color=(0.80, 0.81, 0.84), fog_m=1600.0),
    # Tokyo: clear night, lit expressway
    "night_clear": Condition(-25.0, 90.0, (0.0, 0.0, 0.0), (0.07, 0.08, 0.12), (0.01, 0.015, 0.05),
                             (0.10, 0.10, 0.16), clouds=0.1, cloud_color=(0.12, 0.12, 0.16), fog_m=1500.0,
                             headlights=1.0, lamps=1.0, windows=1.0, stars=True),
    "morning": Condition(14.0, 80.0, (0.70, 0.56, 0.38), (0.38, 0.42, 0.50), (0.30, 0.48, 0.78),
                         (0.88, 0.80, 0.70), clouds=0.3, cloud_color=(0.98, 0.88, 0.80), fog_m=1800.0),
    "noon": Condition(68.0, 180.0, (0.66, 0.64, 0.60), (0.48, 0.50, 0.55), (0.20, 0.42, 0.82),
                      (0.66, 0.78, 0.92), clouds=0.25, fog_m=3000.0),
    "evening": Condition(12.0, 280.0, (0.72, 0.50, 0.30), (0.36, 0.36, 0.44), (0.26, 0.38, 0.66),
                         (0.92, 0.72, 0.52), clouds=0.35, cloud_color=(1.0, 0.80, 0.62), fog_m=1800.0,
                         headlights=0.3),
    "dusk": Condition(-2.0, 295.0, (0.35, 0.16, 0.08), (0.20, 0.19, 0.27), (0.10, 0.14, 0.34),
                      (0.80, 0.45, 0.30), clouds=0.4, cloud_color=(0.70, 0.42, 0.38), fog_m=1400.0,
                      headlights=0.8, lamps=0.7, windows=0.6),
    "night": Condition(-30.0, 0.0, (0.0, 0.0, 0.0), (0.04, 0.045, 0.07), (0.005, 0.008, 0.025),
                       (0.05, 0.05, 0.08), clouds=0.2, cloud_color=(0.06, 0.06, 0.08), fog_m=1200.0,
                       headlights=1.0, lamps=0.8, windows=0.8, stars=True),
}


def get_condition(name: str) -> Condition:
    """The named condition; ValueError lists the allowed names."""
    if name not in CONDITIONS:
        raise ValueError(f"unknown condition {name!r}; allowed: {', '.join(sorted(CONDITIONS))}")
    return CONDITIONS[name]


def sun_vector(c: Condition) -> np.ndarray:
    el, az = math.radians(c.sun_elevation_deg), math.radians(c.sun_azimuth_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


# light-parameter vector layout (read by the kernels)
L_SUN = 0      # 3: sun direction
L_SUNC = 3     # 3: sun colour (zeroed when below the horizon)
L_AMB = 6      # 3: ambient
L_FOG = 9      # 3: fog colour
L_FOGINV = 12  # 1/fog distance
L_HEAD = 13    # headlight strength
L_LAMP = 14    # street lamp strength
L_WIN = 15     # lit-window strength
L_TUN = 16     # tunnel lamp strength
NLIGHT = 17


def light_vector(c: Condition) -> np.ndarray:
    v = np.zeros(NLIGHT)
    sun = sun_vector(c)
    v[L_SUN:L_SUN + 3] = sun
    fade = min(1.0, max(0.0, (c.sun_elevation_deg + 1.0) / 6.0))
    v[L_SUNC:L_SUNC + 3] = np.asarray(c.sun_color) * fade
    v[L_AMB:L_AMB + 3] = c.ambient
    v[L_FOG:L_FOG + 3] = c.fog_color if c.fog_color is not None else c.horizon
    v[L_FOGINV] = 1.0 / max(c.fog_m, 1.0)
    v[L_HEAD] = c.headlights
    v[L_LAMP] = c.lamps
    v[L_WIN] = c.windows
    v[L_TUN] = max(0.6, c.lamps)
    return v


# ---- sky panorama ----
TAN_MIN, TAN_MAX = -0.6, 1.8


def _periodic_noise(rng: np.random.Generator, shape: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """Smooth value noise in [0, 1], periodic along axis 1 (azimuth)."""
    base = rng.random((cells[0] + 2, cells[1]))
    yy = np.linspace(0, cells[0], shape[0])[:, None] * np.ones((1, shape[1]))
    xx = np.ones((shape[0], 1)) * np.linspace(0, cells[1], shape[1], endpoint=False)[None, :]
    return map_coordinates(base, [yy, xx], order=3, mode="grid-wrap")


def fbm(rng: np.random.Generator, shape: tuple[int, int], base_cells: tuple[int, int], octaves: int = 4) -> np.ndarray:
    out = np.zeros(shape)
    amp, tot = 1.0, 0.0
    for o in range(octaves):
        cells = (base_cells[0] * 2 ** o, base_cells[1] * 2 ** o)
        out += amp * _periodic_noise(rng, shape, cells)
        tot += amp
        amp *= 0.5
    return out / tot


def _torus_fbm(rng: np.random.Generator, size: int, cells: int, octaves: int = 4) -> np.ndarray:
    """Smooth value noise periodic in both axes (a tileable texture)."""
    out = np.zeros((size, size))
    amp, tot = 1.0, 0.0
    for o in range(octaves):
        c = cells * 2 ** o
        base = rng.random((c, c))
        ax = np.linspace(0, c, size, endpoint=False)
        yy, xx = np.meshgrid(ax, ax, indexing="ij")
        out += amp * map_coordinates(base, [yy, xx], order=3, mode="grid-wrap")
        tot += amp
        amp *= 0.5
    return out / tot


def build_sky(c: Condition, skyline: str, n_az: int, n_el: int, seed: int = 0,
              skyline_height: float = 0.03) -> np.ndarray:
    """Sky panorama (n_el, n_az, 3) float32 over tan(elevation) in [TAN_MIN, TAN_MAX] and azimuth [0, 2 pi).

    `skyline` ('hills', 'city', 'flat') draws distant landmarks along the horizon: wooded hills,
    a city skyline (lit windows at night) or a low line of distant trees.
    """
    rng = np.random.default_rng(10_000 + seed)
    tan_el = np.linspace(TAN_MIN, TAN_MAX, n_el)[:, None]
    az = np.linspace(0, 2 * np.pi, n_az, endpoint=False)[None, :]
    el = np.arctan(tan_el)
    zen, hor = np.asarray(c.zenith), np.asarray(c.horizon)
    up = np.clip(el / (np.pi / 2), 0, 1) ** 0.45
    sky = hor[None, None, :] * (1 - up[..., None]) + zen[None, None, :] * up[..., None]
    sky = np.broadcast_to(sky, (n_el, n_az, 3)).copy()
    # sun glow and disc
    sun = sun_vector(c)
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el) * np.ones_like(az)], axis=-1)
    cosang = np.clip(d @ sun, -1, 1)
    ang = np.arccos(cosang)
    glow_col = np.asarray(c.sun_color) / max(max(c.sun_color), 1e-3)
    if c.sun_elevation_deg > -8:
        vis = min(1.0, (c.sun_elevation_deg + 8) / 10.0) * (1.0 - 0.8 * c.clouds)
        sky += (vis * 0.35 * np.exp(-ang / 0.25))[..., None] * glow_col
        sky += (vis * 1.5 * np.clip((0.035 - ang) / 0.01, 0, 1))[..., None] * np.array([1.0, 0.97, 0.9])
    if c.stars:
        star = rng.random((n_el, n_az)) > 0.9985
        sky += (star * (el > 0.08) * 0.5)[..., None]
    # clouds: a periodic noise texture on a flat cloud deck, seen in perspective
    if c.clouds > 0:
        tex = _torus_fbm(rng, 256, 4, octaves=5)
        tex = (tex - tex.min()) / max(tex.max() - tex.min(), 1e-6)
        d = 1.0 / np.maximum(tan_el, 0.02)            # distance to the deck (deck height = 1)
        u = (d * np.cos(az)) * 0.18 * 256 / 4
        v = (d * np.sin(az)) * 0.18 * 256 / 4
        noise = map_coordinates(tex, [np.broadcast_to(v, (n_el, n_az)).ravel(), np.broadcast_to(u, (n_el, n_az)).ravel()],
                                order=1, mode="grid-wrap").reshape(n_el, n_az)
        # far away the texture averages out (no shimmering near the horizon)
        far = np.clip((d - 3.0) / 12.0, 0, 1)
        noise = noise * (1 - far) + 0.5 * far
        thr = 1.0 - c.clouds
        cover = np.clip((noise - thr * 0.75 - 0.05) / 0.25, 0, 1) * np.clip(tan_el / 0.05, 0, 1)
        if c.clouds > 0.7:
            cover = np.maximum(cover, np.clip(tan_el / 0.05, 0, 1) * (c.clouds - 0.1))
        shade = 0.85 + 0.25 * np.clip((noise - 0.5) * 2.5, -1, 1)
        ccol = np.asarray(c.cloud_color)[None, None, :] * shade[..., None]
        sky = sky * (1 - cover[..., None]) + ccol * cover[..., None]
    # distant landmarks along the horizon
    prof = fbm(rng, (1, n_az), (1, 16), octaves=5)[0]
    if skyline == "hills":
        top = skyline_height * (0.5 + 2.0 * prof)
        col = np.asarray(c.horizon) * 0.55 + np.array([0.02, 0.06, 0.03])
    elif skyline == "city":
        blocks = rng.random(n_az // 3 + 1).repeat(3)[:n_az]
        top = skyline_height * (0.2 + 1.6 * blocks ** 2) * (0.5 + prof)
        col = np.asarray(c.horizon) * 0.5 + 0.03
    else:
        top = skyline_height * 0.25 * (0.6 + 0.8 * prof)
        col = np.asarray(c.horizon) * 0.45 + np.array([0.02, 0.05, 0.02])
    mask = (tan_el < top[None, :]) & (tan_el > -0.02)
    land = np.broadcast_to(col, (n_el, n_az, 3)).copy()
    if skyline == "city" and c.windows > 0:
        lit = (rng.random((n_el, n_az)) > 0.75) * c.windows
        land += lit[..., None] * np.array([0.55, 0.45, 0.25])
    sky = np.where(mask[..., None], land, sky)
    below = tan_el < -0.02
    fog = np.asarray(c.fog_color if c.fog_color is not None else c.horizon)
    ground = fog * 0.75
    sky = np.where(np.broadcast_to(below[..., None], sky.shape), ground, sky)
    return np.clip(sky, 0, 1).astype(np.float32)
