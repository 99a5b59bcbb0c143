"""The per-track scene the renderer marches through, built once per track and cached.

A scene has three parts (see docs/render.md):

* a world grid (cell `cell` m) holding for every cell the track coordinates (s, n) of its nearest
  centre-line point and the ground height (track surface with banking near the track, smooth
  terrain with hills farther out) plus a forest/field mix used to colour distant terrain;
* a per-s table (one row per metre of centre line) with everything the ground shader and the
  'curtains' need: limits, curbs, run-off, walls and two layers of scenery (trees, grandstands,
  buildings) on each side as vertical surfaces at a lateral offset, tunnel ceilings, lamps;
* a list of boxes across the track (braking boards, gantry, lamp posts, bridges, tunnel portals),
  sorted by s.

Scenery comes from the track file's `scenery:` and `tunnels:` keys, with procedural defaults
derived from the track (tree lines where nothing is given, braking boards before big stops,
street lamps on walled circuits, a start/finish gantry).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.ndimage import binary_opening, distance_transform_edt, gaussian_filter, zoom

from ..sim import track_kernels as tk

# ---- per-s table columns ----
T_X, T_Y, T_Z, T_TX, T_TY, T_TANB = 0, 1, 2, 3, 4, 5
T_W = 6        # +side (0 left, 1 right): track half-width to the limit
T_C = 8        # curb width
T_RUN = 10     # run-off surface code
T_RIB = 12     # lateral extent where the exact track height formula is used
T_LAYER = 14   # layer k, side sd: offset at 14+6k+sd, type at 16+6k+sd, height at 18+6k+sd
NLAYER = 3     # 0 = wall/barrier, 1 = near scenery, 2 = far scenery
T_CEIL = 32    # tunnel ceiling height above the road (0 = open sky)
T_SKY = 33     # sky visibility of the road (1 open, 0 tunnel, 0.35 under a bridge)
T_LAMP = 34    # street-lamp pools on the road (0/1)
T_CLEAR = 35   # +side: lateral clearance before the grid belongs to another part of the track
NT = 37

# curtain (layer) types
C_NONE, C_CONCRETE, C_ARMCO, C_TYRES, C_TREES, C_STAND, C_BUILDING, C_TUNNEL, C_HEDGE = 0, 1, 2, 3, 4, 5, 6, 7, 8
CURTAIN_TYPES = {"concrete": C_CONCRETE, "armco": C_ARMCO, "tyres": C_TYRES, "trees": C_TREES,
                 "grandstand": C_STAND, "building": C_BUILDING, "tunnel": C_TUNNEL, "hedge": C_HEDGE}
BARRIER_HEIGHT = {C_CONCRETE: 1.0, C_ARMCO: 0.8, C_TYRES: 0.9, C_TUNNEL: 16.0}

# box columns and types
B_S0, B_S1, B_N0, B_N1, B_HB, B_HT, B_TYPE, B_PARAM = 0, 1, 2, 3, 4, 5, 6, 7
NB = 8
X_BOARD, X_BEAM, X_POST, X_PORTAL, X_BRIDGE, X_LAMPPOST, X_LAMPHEAD = 1, 2, 3, 4, 5, 6, 7

# grid channels
G_S, G_N, G_H, G_FOREST = 0, 1, 2, 3

TUNNEL_CEILING = 5.5
COARSE = 4  # coarse grid: every 4th node
LAMP_HEIGHT = 9.0


@dataclass
class Scene:
    """Everything the kernels need about one track (arrays only; see module docstring)."""

    name: str
    length: float
    ds: float
    table: np.ndarray       # (Ns, NT) float64
    grid: np.ndarray        # (GH, GW, 4) float32
    gmeta: np.ndarray       # [x0, y0, cell, GW, GH, hmax]
    cgrid: np.ndarray       # every COARSE-th node of grid (for far samples)
    cmeta: np.ndarray
    boxes: np.ndarray       # (nb, NB) float64 sorted by s0
    box_by_s1: np.ndarray   # indices of boxes sorted by s1
    skyline: str            # 'hills', 'city' or 'flat'
    terrain: str            # 'countryside', 'parkland' or 'city'
    tunnels: list


_CACHE: dict = {}


def get_scene(track, seed: int = 0) -> Scene:
    """The cached scene of a track (built on first use: about a second for a 7 km circuit)."""
    key = (track.name, round(track.length, 3), track.geom.shape[0], seed, id(track.meta))
    sc = _CACHE.get(key)
    if sc is None:
        sc = build_scene(track, seed)
        _CACHE[key] = sc
    return sc


def _mask(s, a, b, length):
    a = a % length
    b = b % length
    if a <= b:
        return (s >= a) & (s < b)
    return (s >= a) | (s < b)


def _side_list(side):
    if side in (None, "both"):
        return (0, 1)
    if side == "left":
        return (0,)
    if side == "right":
        return (1,)
    raise ValueError(f"scenery side must be left, right or both, got {side!r}")


def build_scene(track, seed: int = 0) -> Scene:
    rng = np.random.default_rng(seed)
    g = track.geom
    L = track.length
    n = len(g)
    s = np.arange(n) * track.ds
    meta = track.meta or {}
    scen = meta.get("scenery") or {}
    if scen is True:
        scen = {}
    T = np.zeros((n, NT))
    T[:, T_X], T[:, T_Y], T[:, T_Z] = g[:, tk.X], g[:, tk.Y], g[:, tk.Z]
    tn = np.hypot(g[:, tk.TX], g[:, tk.TY])
    T[:, T_TX], T[:, T_TY] = g[:, tk.TX] / tn, g[:, tk.TY] / tn
    T[:, T_TANB] = np.tan(g[:, tk.BANK])
    T[:, T_W], T[:, T_W + 1] = g[:, tk.WIDTH_L], g[:, tk.WIDTH_R]
    T[:, T_C], T[:, T_C + 1] = g[:, tk.CURB_L], g[:, tk.CURB_R]
    T[:, T_RUN], T[:, T_RUN + 1] = g[:, tk.RUNOFF_L], g[:, tk.RUNOFF_R]
    wall = np.stack([g[:, tk.WALL_L], g[:, tk.WALL_R]], axis=1)
    T[:, T_SKY] = 1.0

    # ---- grid ----
    grid, gmeta = _build_grid(track, T, rng, scen)
    clear = _clearance(grid, gmeta, T, L, track.ds)
    T[:, T_CLEAR], T[:, T_CLEAR + 1] = clear[:, 0], clear[:, 1]
    width = np.stack([T[:, T_W], T[:, T_W + 1]], axis=1)
    curb = np.stack([T[:, T_C], T[:, T_C + 1]], axis=1)

    walled = np.mean((wall < width + curb + 4.0).all(axis=1)) > 0.5
    terrain = (scen.get("terrain") or {}).get("type") if isinstance(scen.get("terrain"), dict) else None
    zr = float(g[:, tk.Z].max() - g[:, tk.Z].min())
    if terrain is None:
        terrain = "city" if (walled or scen.get("buildings")) and not scen.get("grandstands") and walled else \
            ("countryside" if zr > 30 else "parkland")
    skyline = scen.get("skyline")
    if skyline not in ("hills", "city", "flat"):
        skyline = {"city": "city", "countryside": "hills"}.get(terrain, "flat")

    # ---- layer 0: walls and barriers ----
    for sd in (0, 1):
        has = wall[:, sd] < 1e5
        off = np.where(has, wall[:, sd], 0.0)
        close = wall[:, sd] - width[:, sd] - curb[:, sd] < 3.5
        typ = np.where(has, np.where(close, C_CONCRETE, C_ARMCO), C_NONE).astype(float)
        T[:, T_LAYER + sd] = off
        T[:, T_LAYER + 2 + sd] = typ
        T[:, T_LAYER + 4 + sd] = [BARRIER_HEIGHT.get(int(t), 0.0) for t in typ]
    for e in scen.get("barriers") or []:
        m = _mask(s, float(e["from"]), float(e["to"]), L) if e["from"] != e["to"] else np.ones(n, bool)
        typ = CURTAIN_TYPES.get(e.get("type", "concrete"))
        if typ is None or typ not in BARRIER_HEIGHT:
            raise ValueError(f"scenery.barriers type must be concrete, armco or tyres, got {e.get('type')!r}")
        for sd in _side_list(e.get("side")):
            mm = m & (wall[:, sd] < 1e5)
            T[mm, T_LAYER + 2 + sd] = typ
            T[mm, T_LAYER + 4 + sd] = float(e.get("height", BARRIER_HEIGHT[typ]))

    # ---- layers 1 and 2: grandstands, buildings, trees ----
    edge = np.where(wall < 1e5, wall, width + curb + 8.0)  # where scenery may start
    occupied = np.zeros((n, 2), bool)

    def put(layer, m, sd, typ, off, height):
        T[m, T_LAYER + 12 * 0 + 6 * layer + sd] = off[m] if np.ndim(off) else off
        T[m, T_LAYER + 6 * layer + 2 + sd] = typ
        T[m, T_LAYER + 6 * layer + 4 + sd] = height[m] if np.ndim(height) else height

    for e in scen.get("grandstands") or []:
        m = _mask(s, float(e["from"]), float(e["to"]), L)
        for sd in _side_list(e.get("side")):
            off = edge[:, sd] + float(e.get("distance", 3.0))
            put(1, m, sd, C_STAND, off, float(e.get("height", 11.0)))
            occupied[m, sd] = True
    for e in scen.get("buildings") or []:
        m = _mask(s, float(e["from"]), float(e["to"]), L)
        for sd in _side_list(e.get("side")):
            off = edge[:, sd] + float(e.get("distance", 6.0))
            put(1, m, sd, C_BUILDING, off, float(e.get("height", 20.0)))
            if terrain == "city":
                put(2, m, sd, C_BUILDING, off + 30.0, 1.6 * float(e.get("height", 20.0)))
            occupied[m, sd] = True
    trees = scen.get("trees", True)
    if isinstance(trees, list):
        for e in trees:
            m = _mask(s, float(e["from"]), float(e["to"]), L)
            for sd in _side_list(e.get("side")):
                off = width[:, sd] + curb[:, sd] + float(e.get("distance", 25.0))
                off = np.maximum(off, edge[:, sd] + 2.0)
                hh = float(e.get("height", 13.0))
                free = m & ~occupied[:, sd]
                put(1, free, sd, C_TREES, off, hh)
                put(2, m & occupied[:, sd], sd, C_TREES, off + 12.0, hh)
                occupied[free, sd] = True
    elif trees:
        # procedural tree lines: near where nothing else stands, a far line behind everything
        if terrain == "city":
            for sd in (0, 1):
                m = ~occupied[:, sd]
                off = edge[:, sd] + 6.0 + 4.0 * _smooth_noise(rng, n, 80)
                hh = 14.0 + 22.0 * _smooth_noise(rng, n, 60)
                put(1, m, sd, C_BUILDING, off, hh)
                put(2, np.ones(n, bool) & (T[:, T_LAYER + 6 * 2 + 2 + sd] == 0), sd, C_BUILDING, off + 35.0, 1.5 * hh + 10)
        else:
            for sd in (0, 1):
                jitter = _smooth_noise(rng, n, 150)
                m = ~occupied[:, sd]
                off = edge[:, sd] + 8.0 + 25.0 * jitter
                put(1, m, sd, C_TREES, off, 9.0 + 7.0 * _smooth_noise(rng, n, 90))
                farm = T[:, T_LAYER + 6 * 2 + 2 + sd] == 0
                put(2, farm, sd, C_TREES, np.maximum(off, edge[:, sd]) + 30.0 + 25 * _smooth_noise(rng, n, 200),
                    13.0 + 7.0 * _smooth_noise(rng, n, 120))
    # scenery must stay inside this stretch's own part of the grid
    for layer in (1, 2):
        for sd in (0, 1):
            oc, tc = T_LAYER + 6 * layer + sd, T_LAYER + 6 * layer + 2 + sd
            # steps in the offset (wall sections, scenery starts) become short ramps
            k = max(1, int(8.0 / track.ds))
            ker = np.ones(2 * k + 1) / (2 * k + 1)
            off = T[:, oc]
            T[:, oc] = np.convolve(np.r_[off[-k:], off, off[:k]], ker, mode="valid")
            # scenery that would reach into another stretch's part of the grid is dropped (squeezing
            # it in would make it zigzag); short gaps are closed so it does not flicker on and off
            lim = clear[:, sd] - 1.0
            bad = (T[:, oc] > lim) | (T[:, oc] < edge[:, sd] + 1.0)
            T[bad, tc] = C_NONE
            # no slivers: drop pieces shorter than 12 m
            keep = binary_opening(T[:, tc] > 0, structure=np.ones(max(3, int(12.0 / track.ds))))
            T[~keep, tc] = C_NONE
    # exact-height ribbon
    for sd in (0, 1):
        rib = np.where(wall[:, sd] < 1e5, wall[:, sd], width[:, sd] + curb[:, sd] + 20.0) + 2.0
        T[:, T_RIB + sd] = np.minimum(rib, clear[:, sd])

    # ---- tunnels, bridges, boxes ----
    boxes = []
    tunnels = []
    for e in meta.get("tunnels") or []:
        a, b = float(e["from"]), float(e["to"])
        hc = float(e.get("height", TUNNEL_CEILING))
        m = _mask(s, a, b, L)
        tunnels.append((a, b))
        T[m, T_CEIL] = hc
        T[m, T_SKY] = 0.0
        for sd in (0, 1):
            w_in = np.where(wall[:, sd] < 1e5, np.minimum(wall[:, sd], width[:, sd] + curb[:, sd] + 3.0),
                            width[:, sd] + curb[:, sd] + 1.5)
            T[m, T_LAYER + sd] = w_in[m]
            T[m, T_LAYER + 2 + sd] = C_TUNNEL
            T[m, T_LAYER + 4 + sd] = hc + 8.0
            for layer in (1, 2):
                T[m, T_LAYER + 6 * layer + 2 + sd] = C_NONE
        ia, ib = int(a / track.ds) % n, int(b / track.ds) % n
        for sc_, i in ((a, ia), (b, ib)):
            # a portal facade: the lintel over the opening and a pillar of rock/concrete each side
            wl, wr = T[i, T_LAYER], T[i, T_LAYER + 1]
            s0 = sc_ - 1.0 if sc_ == a else sc_
            boxes.append([s0 % L, (s0 + 1.0) % L, -wr - 0.5, wl + 0.5, hc, hc + 8.0, X_PORTAL, 0])
            boxes.append([s0 % L, (s0 + 1.0) % L, wl, wl + 14.0, 0.0, hc + 8.0, X_PORTAL, 0])
            boxes.append([s0 % L, (s0 + 1.0) % L, -wr - 14.0, -wr, 0.0, hc + 8.0, X_PORTAL, 0])
    for e in scen.get("bridges") or []:
        sb = float(e["s"])
        half = float(e.get("width", 10.0)) / 2
        h0 = float(e.get("height", 6.0))
        i = int(sb / track.ds) % n
        wl = min(T[i, T_CLEAR], (wall[i, 0] if wall[i, 0] < 1e5 else width[i, 0] + 20) + 25)
        wr = min(T[i, T_CLEAR + 1], (wall[i, 1] if wall[i, 1] < 1e5 else width[i, 1] + 20) + 25)
        boxes.append([(sb - half) % L, (sb + half) % L, -wr, wl, h0, h0 + 1.6, X_BRIDGE, 0])
        T[_mask(s, sb - half, sb + half, L), T_SKY] = 0.35
    gantry = scen.get("gantry", {"s": 0.0})
    if gantry:
        sg = float(gantry.get("s", 0.0)) if isinstance(gantry, dict) else 0.0
        i = int(sg / track.ds) % n
        wl, wr = width[i, 0] + curb[i, 0] + 1.5, width[i, 1] + curb[i, 1] + 1.5
        boxes.append([sg % L, (sg + 1.2) % L, -wr - 0.6, wl + 0.6, 6.2, 7.6, X_BEAM, 0])
        boxes.append([sg % L, (sg + 1.2) % L, wl, wl + 0.6, 0.0, 7.6, X_POST, 0])
        boxes.append([sg % L, (sg + 1.2) % L, -wr - 0.6, -wr, 0.0, 7.6, X_POST, 0])
    boards = scen.get("boards", True)
    if boards:
        blist = boards if isinstance(boards, list) else _braking_boards(track, T)
        for e in blist:
            sb = float(e["s"]) % L
            i = int(sb / track.ds) % n
            sd = 0 if e.get("side", "right") == "left" else 1
            sg = 1.0 if sd == 0 else -1.0
            inner = width[i, sd] + curb[i, sd] + 1.5
            if wall[i, sd] < 1e5:
                inner = min(inner, wall[i, sd] - 1.6)
            inner = max(inner, width[i, sd] + 0.3)
            n0, n1 = sorted((sg * inner, sg * (inner + 1.3)))
            boxes.append([sb, (sb + 0.25) % L, n0, n1, 0.3, 2.1, X_BOARD, float(e.get("bars", 1))])
    lamps = scen.get("lamps", walled)
    if lamps:
        spacing = float(lamps.get("spacing", 45.0)) if isinstance(lamps, dict) else 45.0
        hl = float(lamps.get("height", LAMP_HEIGHT)) if isinstance(lamps, dict) else LAMP_HEIGHT
        T[:, T_LAMP] = 1.0
        for k, sl in enumerate(np.arange(0.0, L - spacing * 0.5, spacing)):
            sd = k % 2
            i = int(sl / track.ds) % n
            if T[i, T_CEIL] > 0:
                continue
            sg = 1.0 if sd == 0 else -1.0
            base = wall[i, sd] - 0.3 if wall[i, sd] < 1e5 else width[i, sd] + curb[i, sd] + 3.0
            n0, n1 = sorted((sg * base, sg * (base + 0.3)))
            boxes.append([sl, sl + 0.3, n0, n1, 0.0, hl, X_LAMPPOST, 0])
            n0, n1 = sorted((sg * (base - 2.2), sg * (base + 0.3)))
            boxes.append([sl - 0.2, sl + 0.5, n0, n1, hl - 0.35, hl, X_LAMPHEAD, 0])
    T[:, T_LAMP] *= T[:, T_SKY] > 0.5
    bx = np.array(boxes, dtype=np.float64).reshape(-1, NB)
    if len(bx):
        bx[:, B_S0] %= L
        bx[:, B_S1] %= L
        bx = bx[np.argsort(bx[:, B_S0], kind="stable")]
    by1 = np.argsort(bx[:, B_S1], kind="stable").astype(np.int64) if len(bx) else np.zeros(0, np.int64)
    hmax = float(grid[..., G_H].max()) + 60.0
    gmeta[5] = hmax
    cgrid = np.ascontiguousarray(grid[::COARSE, ::COARSE])
    cmeta = np.array([gmeta[0], gmeta[1], gmeta[2] * COARSE, cgrid.shape[1], cgrid.shape[0], hmax])
    return Scene(track.name, float(L), float(track.ds), np.ascontiguousarray(T), grid, gmeta, cgrid, cmeta, bx, by1,
                 skyline, terrain, tunnels)


def _smooth_noise(rng, n, scale):
    """Periodic smooth noise in [0, 1] over n samples with features of about `scale` samples."""
    k = max(2, int(n / scale))
    base = rng.random(k)
    x = np.arange(n) * k / n
    i = np.floor(x).astype(int)
    f = x - i
    f = f * f * (3 - 2 * f)
    return base[i % k] * (1 - f) + base[(i + 1) % k] * f


def _braking_boards(track, T) -> list[dict]:
    """Boards at 150/100/50 m before corners that follow a long straight (the big stops)."""
    g = track.geom
    n = len(g)
    ds = track.ds
    k = np.abs(g[:, tk.KAPPA])
    win = max(1, int(15 / ds))
    ks = np.convolve(np.r_[k[-win:], k, k[:win]], np.ones(2 * win + 1) / (2 * win + 1), mode="same")[win:-win]
    tight = ks > 1 / 110.0
    straight = ks < 1 / 600.0
    out = []
    need = int(250 / ds)
    run = 0
    i0 = int(np.argmax(~tight)) if tight.any() else 0
    for kk in range(n):
        i = (i0 + kk) % n
        if straight[i]:
            run += 1
        elif tight[i]:
            if run >= need:
                turn_left = g[i, tk.KAPPA] > 0
                side = "right" if turn_left else "left"
                for d, bars in ((150, 3), (100, 2), (50, 1)):
                    out.append({"s": (i * ds - d) % track.length, "side": side, "bars": bars})
            run = 0
        else:
            run = run + 1 if run > 0 and ks[i] < 1 / 300.0 else 0
    return out


def _build_grid(track, T, rng, scen):
    g = track.geom
    L = track.length
    ds = track.ds
    x, y = g[:, tk.X], g[:, tk.Y]
    margin = 500.0
    span = max(x.max() - x.min(), y.max() - y.min()) + 2 * margin
    cell = 1.0 if span < 1200 else 2.0
    x0, y0 = x.min() - margin, y.min() - margin
    gw = int((x.max() + margin - x0) / cell) + 2
    gh = int((y.max() + margin - y0) / cell) + 2
    # nearest centre-line sample of every cell: rasterise the line, then an exact Euclidean
    # distance transform gives each cell its nearest line cell; refine on the segments around it
    sub = 4
    sd = np.arange(len(g) * sub) / sub
    i = sd.astype(int) % len(g)
    j = (i + 1) % len(g)
    f = sd - np.floor(sd)
    px = x[i] * (1 - f) + x[j] * f
    py = y[i] * (1 - f) + y[j] * f
    cx = np.clip(np.round((px - x0) / cell).astype(int), 0, gw - 1)
    cy = np.clip(np.round((py - y0) / cell).astype(int), 0, gh - 1)
    line = np.full((gh, gw), -1, np.int64)
    line[cy, cx] = i
    _, (iy, ix) = distance_transform_edt(line < 0, return_indices=True)
    idx = line[iy, ix].ravel()
    gx = x0 + np.arange(gw) * cell
    gy = y0 + np.arange(gh) * cell
    X, Y = np.meshgrid(gx, gy)
    pts = np.c_[X.ravel(), Y.ravel()]
    s_g, n_g = _refine(g, ds, L, pts, idx)
    s_g = s_g.reshape(gh, gw)
    n_g = n_g.reshape(gh, gw)
    # heights: track cross-section near the track, smooth terrain with hills beyond
    ii = (s_g / ds).astype(int) % len(g)
    ff = s_g / ds - np.floor(s_g / ds)
    jj = (ii + 1) % len(g)
    zc = T[ii, T_Z] * (1 - ff) + T[jj, T_Z] * ff
    tb = T[ii, T_TANB] * (1 - ff) + T[jj, T_TANB] * ff
    an = np.abs(n_g)
    wall_l = np.where(g[ii, tk.WALL_L] < 1e5, g[ii, tk.WALL_L], g[ii, tk.WIDTH_L] + 25)
    wall_r = np.where(g[ii, tk.WALL_R] < 1e5, g[ii, tk.WALL_R], g[ii, tk.WIDTH_R] + 25)
    rib = np.where(n_g >= 0, wall_l, wall_r) + 2.0
    h_track = zc + np.clip(n_g, -rib, rib) * tb
    cs = cell
    h_smooth = gaussian_filter(zc, sigma=60.0 / cs, mode="nearest")
    zr = float(g[:, tk.Z].max() - g[:, tk.Z].min())
    terr = scen.get("terrain") if isinstance(scen.get("terrain"), dict) else {}
    hills = float(terr.get("hills", min(60.0, 4.0 + 0.5 * zr)))
    # smooth value noise on a coarse lattice, upsampled
    nz_lr = rng.random((max(4, gh * int(cs) // 160 + 3), max(4, gw * int(cs) // 160 + 3)))
    nz = zoom(nz_lr, (gh / nz_lr.shape[0], gw / nz_lr.shape[1]), order=3, mode="nearest")[:gh, :gw]
    nz = np.pad(nz, ((0, max(0, gh - nz.shape[0])), (0, max(0, gw - nz.shape[1]))), mode="edge")
    far = np.clip((an - rib - 40.0) / 260.0, 0, 1)
    far = far * far * (3 - 2 * far)
    w = np.clip((an - rib) / 40.0, 0, 1)
    h = (1 - w) * h_track + w * h_smooth + far * hills * (0.25 + nz)
    # keep the terrain below the walls' feet so it never hides the track behind a lip
    forest_lr = rng.random((max(4, gh * int(cs) // 60 + 3), max(4, gw * int(cs) // 60 + 3)))
    forest = zoom(forest_lr, (gh / forest_lr.shape[0], gw / forest_lr.shape[1]), order=1, mode="nearest")[:gh, :gw]
    forest = np.pad(forest, ((0, max(0, gh - forest.shape[0])), (0, max(0, gw - forest.shape[1]))), mode="edge")
    forest = np.clip((forest - 0.45) * 3.0, 0, 1) * np.clip((an - rib - 10) / 60.0, 0, 1)
    grid = np.empty((gh, gw, 4), np.float32)
    grid[..., G_S] = s_g
    grid[..., G_N] = n_g
    grid[..., G_H] = h
    grid[..., G_FOREST] = forest
    gmeta = np.array([x0, y0, cell, gw, gh, 0.0])
    return grid, gmeta


@njit(cache=True)
def _refine(g, ds, length, pts, idx):
    """Exact projection of each point on the two segments around its nearest sample."""
    m = pts.shape[0]
    n = g.shape[0]
    s_out = np.empty(m)
    n_out = np.empty(m)
    for k in range(m):
        best = 1e300
        bs = 0.0
        bn = 0.0
        for off in (-3, -2, -1, 0, 1, 2):
            i = (idx[k] + off) % n
            d2, s, lat = tk._project_on_segment(g, ds, i, pts[k, 0], pts[k, 1])
            if d2 < best:
                best, bs, bn = d2, s, lat
        s_out[k] = tk.wrap_s(bs, length)
        n_out[k] = bn
    return s_out, n_out


@njit(cache=True)
def _clearance(grid, gmeta, T, length, ds):
    """Per s and side, how far out (m) the grid still maps back to this stretch of track."""
    n = T.shape[0]
    out = np.empty((n, 2))
    x0, y0, cell = gmeta[0], gmeta[1], gmeta[2]
    gw, gh = int(gmeta[3]), int(gmeta[4])
    for i in range(n):
        for sd in range(2):
            sg = 1.0 if sd == 0 else -1.0
            lim = 300.0
            d = 2.0
            while d < 300.0:
                px = T[i, T_X] - sg * d * T[i, T_TY]
                py = T[i, T_Y] + sg * d * T[i, T_TX]
                ix = int((px - x0) / cell + 0.5)
                iy = int((py - y0) / cell + 0.5)
                if ix < 0 or iy < 0 or ix >= gw or iy >= gh:
                    break
                s2 = grid[iy, ix, 0]
                n2 = grid[iy, ix, 1]
                dsd = (s2 - i * ds + 0.5 * length) % length - 0.5 * length
                if abs(dsd) > 0.6 * d + 3.0 or abs(n2 - sg * d) > 0.3 * d + 2.0:
                    lim = d - 2.0
                    break
                d += 2.0
            out[i, sd] = max(lim, 1.0)
    return out
