#!/usr/bin/env python3
"""Fit a compact layout (straights, arcs, clothoids) to a public centre line.

usage:
    python tools/fit_track_layout.py REF.csv [--track monza|spa] [--update pixelracer/sim/data/tracks/NAME.yaml]

A development tool: it reads a racetrack-database centre line (`x_m,y_m,w_tr_right_m,w_tr_left_m`,
closed loop, first point on the start/finish line, rows in driving direction) at run time and
prints a layout of a few dozen pieces that follows it, with corner names from the table below.
With `--update FILE` the `start:`/`layout:` block between the markers

    # >>> fitted layout (tools/fit_track_layout.py) >>>
    ...
    # <<< fitted layout <<<

in FILE is replaced and the rest of the file (widths, elevation, curbs, ...) is left alone.
The reference points themselves are never written anywhere: only the fitted piece parameters.

Method:
 1. resample the reference every metre on a periodic cubic spline; heading and curvature from it;
 2. split the smoothed curvature into piecewise-constant plateaus (optimal segmentation by dynamic
    programming, the penalty chosen so the count is near `--plateaus`); plateaus with |k| below
    1/4000 m become straights, the others arcs, with a clothoid at every junction;
 3. least squares (scipy) on all piece lengths and arc curvatures: first the heading profile, then
    the positions, with the lap closure (end point, end heading) as heavily weighted residuals;
 4. round (0.1 m, 0.01 deg), rebuild through the project's own loader and report the shape error
    exactly as /work/shared/tools/track_shape_error.py measures it.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

STRAIGHT_K = 1.0 / 4000.0  # plateaus flatter than this become straights

# Corner names by (approximate) arc length along the reference line, metres from the line.
CORNERS = {
    "monza": [
        ("Rettifilo Tribune (main straight)", 0, 905),
        ("Variante del Rettifilo (T1)", 905, 946),
        ("Variante del Rettifilo (T2)", 946, 1000),
        ("Curva Biassono / Curva Grande (T3)", 1000, 1840),
        ("approach to the Roggia", 1840, 2125),
        ("Variante della Roggia (T4)", 2125, 2168),
        ("Variante della Roggia (T5)", 2168, 2210),
        ("Curva di Lesmo approach", 2210, 2480),
        ("Prima Curva di Lesmo (T6)", 2480, 2630),
        ("between the Lesmos", 2630, 2850),
        ("Seconda Curva di Lesmo (T7)", 2850, 2920),
        ("Curva del Serraglio (under the old banking)", 2920, 3930),
        ("Variante Ascari (T8)", 3930, 3980),
        ("Variante Ascari (T9)", 3980, 4122),
        ("Variante Ascari (T10)", 4122, 4170),
        ("Rettifilo Centro (back straight)", 4170, 5100),
        ("Curva Alboreto / Parabolica (T11)", 5100, 5585),
        ("Rettifilo Tribune (main straight)", 5585, 5800),
    ],
    "spa": [
        ("start/finish straight", 0, 345),
        ("La Source (T1)", 345, 440),
        ("descent to Eau Rouge", 440, 1025),
        ("Eau Rouge (T2)", 1025, 1088),
        ("Raidillon (T3)", 1088, 1250),
        ("Raidillon crest (T4)", 1250, 1345),
        ("Kemmel straight", 1345, 2380),
        ("Les Combes (T5)", 2380, 2465),
        ("Les Combes (T6)", 2465, 2565),
        ("Les Combes (T7)", 2565, 2710),
        ("run down to Bruxelles", 2710, 2975),
        ("Bruxelles (T8)", 2975, 3170),
        ("Speaker's Corner (T9)", 3170, 3365),
        ("run down to Pouhon", 3365, 3755),
        ("Pouhon (T10)", 3755, 3930),
        ("Pouhon (T11)", 3930, 4175),
        ("run to Les Fagnes", 4175, 4430),
        ("Les Fagnes (T12)", 4430, 4605),
        ("Les Fagnes (T13)", 4605, 4760),
        ("run to Campus", 4760, 4905),
        ("Campus (T14)", 4905, 5010),
        ("Stavelot approach", 5010, 5100),
        ("Stavelot (T15)", 5100, 5255),
        ("Paul Frere (T16)", 5255, 5490),
        ("Paul Frere (T16), exit kink", 5490, 5670),
        ("run to Blanchimont", 5670, 5790),
        ("Blanchimont (T17)", 5790, 6300),
        ("approach to the Bus Stop", 6300, 6720),
        ("Bus Stop chicane (T18)", 6720, 6782),
        ("Bus Stop chicane (T19)", 6782, 6850),
        ("start/finish straight", 6850, 7100),
    ],
}

BEGIN = "# >>> fitted layout (tools/fit_track_layout.py) >>>"
END = "# <<< fitted layout <<<"


# ---------------------------------------------------------------- reference
def load_reference(path: Path, ds: float = 1.0):
    data = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    xy = data[:, :2]
    seg = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    knots = np.r_[0.0, np.cumsum(seg)]
    spx = CubicSpline(knots, np.r_[xy[:, 0], xy[0, 0]], bc_type="periodic")
    spy = CubicSpline(knots, np.r_[xy[:, 1], xy[0, 1]], bc_type="periodic")
    length = float(knots[-1])
    s = np.arange(0.0, length, ds)
    dx, dy = spx(s, 1), spy(s, 1)
    psi = np.unwrap(np.arctan2(dy, dx))
    kappa = np.gradient(psi, s)
    return {"s": s, "x": spx(s), "y": spy(s), "psi": psi, "kappa": kappa, "length": length, "xy": xy}


# ---------------------------------------------------------------- segmentation
def segment(psi: np.ndarray, step: float, penalty: float) -> list[tuple[int, int, float]]:
    """Optimal split of the heading profile into straight-line pieces (constant curvature).

    Dynamic programming over segment ends; a segment's cost is the squared residual of a linear
    fit psi ~ a + k s over it, plus `penalty`. Returns (start, end, k) per segment. Fitting the
    heading rather than the curvature weights a corner by its effect on the line's position.
    """
    n = len(psi)
    s = np.arange(n) * step
    c = [np.r_[0.0, np.cumsum(v)] for v in (np.ones(n), s, s * s, psi, s * psi, psi * psi)]

    def sse_and_k(i, j):
        n0, s1, s2, p1, sp, p2 = (cc[j] - cc[i] for cc in c)
        var_s = s2 - s1 * s1 / n0
        cov = sp - s1 * p1 / n0
        k = np.where(var_s > 1e-9, cov / np.where(var_s > 1e-9, var_s, 1.0), 0.0)
        sse = (p2 - p1 * p1 / n0) - k * cov
        return np.maximum(sse, 0.0), k

    best = np.zeros(n + 1)
    prev = np.zeros(n + 1, dtype=int)
    for j in range(1, n + 1):
        i = np.arange(max(0, j - 600), j)
        sse, _ = sse_and_k(i, j)
        tot = best[i] + sse + penalty
        a = int(np.argmin(tot))
        best[j], prev[j] = tot[a], i[a]
    out, j = [], n
    while j > 0:
        i = prev[j]
        _, k = sse_and_k(np.array([i]), j)
        out.append((i, j, float(k[0])))
        j = i
    return out[::-1]


def initial_plateaus(ref, target: int, step: float = 5.0):
    psi = ref["psi"][:: int(step)]
    lo, hi = 1e-6, 1e3
    for _ in range(40):  # bisection on the penalty (log scale) for about `target` plateaus
        mid = math.sqrt(lo * hi)
        if len(segment(psi, step, mid)) > target:
            lo = mid
        else:
            hi = mid
    plateaus = [[k, (j - i) * step] for i, j, k in segment(psi, step, hi)]
    # merge neighbouring straights
    merged = []
    for kk, ln in plateaus:
        if abs(kk) < STRAIGHT_K:
            kk = 0.0
        if merged and merged[-1][0] == 0.0 and kk == 0.0:
            merged[-1][1] += ln
        else:
            merged.append([kk, ln])
    merged[-1][1] += ref["length"] - sum(p[1] for p in merged)
    return merged


# ---------------------------------------------------------------- the model
class Model:
    """plateau_0, clothoid, plateau_1, clothoid, ..., plateau_{m-1}, clothoid (back to plateau_0).

    Parameters: the arc length of every junction (end of a plateau, end of a clothoid; the last one
    is the lap length), then the curvature of every arc. Absolute junction positions keep the
    least-squares problem well conditioned: moving one junction changes the curvature locally
    instead of shifting everything after it.
    """

    def __init__(self, plateaus, psi0, xy0):
        self.kind = ["straight" if p[0] == 0.0 else "arc" for p in plateaus]
        self.m = len(plateaus)
        self.arc_idx = [i for i, kd in enumerate(self.kind) if kd == "arc"]
        self.psi0, self.xy0 = psi0, xy0
        self.n = int(sum(p[1] for p in plateaus))  # about 1 m steps
        k = np.array([p[0] for p in plateaus])
        ln = np.array([p[1] for p in plateaus], dtype=float)
        cl = np.minimum(12.0, 0.25 * np.minimum(ln, np.roll(ln, -1)))
        cl = np.maximum(cl, 1.0)
        ln = np.maximum(ln - 0.5 * cl - 0.5 * np.roll(cl, 1), 1.0)
        self.p0 = np.r_[self.pack_lengths(ln, cl), k[self.arc_idx]]

    @staticmethod
    def pack_lengths(ln, cl):
        return np.cumsum(np.c_[ln, cl].ravel())

    def unpack(self, p):
        m = self.m
        b = np.r_[0.0, p[:2 * m]]
        d = np.maximum(np.diff(b), 0.05)  # junctions that cross give (almost) empty pieces
        ln, cl = d[0::2], d[1::2]
        k = np.zeros(m)
        k[self.arc_idx] = p[2 * m:]
        return ln, cl, k

    def knots(self, p):
        ln, cl, k = self.unpack(p)
        m = self.m
        s = np.cumsum(np.r_[0.0, np.c_[ln, cl].ravel()])
        kap = np.empty(2 * m + 1)
        kap[0] = k[0]
        kap[1::2] = k
        kap[2::2] = np.roll(k, -1)
        return s, kap

    def integrate(self, p, n=None):
        # a fixed sample count keeps the residuals smooth in the lengths (finite-difference Jacobian)
        s_k, k_k = self.knots(p)
        length = s_k[-1]
        n = n or self.n
        s = np.linspace(0.0, length, n + 1)
        k = np.interp(s, s_k, k_k)
        dsf = s[1] - s[0]
        psi = self.psi0 + np.r_[0.0, np.cumsum(0.5 * (k[1:] + k[:-1]) * dsf)]
        c, sn = np.cos(psi), np.sin(psi)
        x = self.xy0[0] + np.r_[0.0, np.cumsum(0.5 * (c[1:] + c[:-1]) * dsf)]
        y = self.xy0[1] + np.r_[0.0, np.cumsum(0.5 * (sn[1:] + sn[:-1]) * dsf)]
        return s, x, y, psi, length

    def bounds(self):
        m = self.m
        b0 = self.p0[:2 * m]
        lo = np.r_[b0 - 250.0, np.full(len(self.arc_idx), -0.2)]
        hi = np.r_[b0 + 250.0, np.full(len(self.arc_idx), 0.2)]
        return lo, hi


def residuals(p, model, ref_s, ref_x, ref_y, ref_psi, ref_len, w_pos, w_psi):
    s, x, y, psi, length = model.integrate(p)
    q = ref_s * (length / ref_len)
    r = []
    if w_pos:
        r.append(w_pos * (np.interp(q, s, x) - ref_x))
        r.append(w_pos * (np.interp(q, s, y) - ref_y))
    if w_psi:
        r.append(w_psi * (np.interp(q, s, psi) - ref_psi))
    turn = psi[-1] - model.psi0
    r.append(np.array([20.0 * (x[-1] - x[0]), 20.0 * (y[-1] - y[0]),
                       2000.0 * (turn - 2 * math.pi * round(turn / (2 * math.pi))),
                       2.0 * (length - ref_len)]))
    return np.concatenate(r)


def fit(ref, plateaus_target: int, max_nfev: int = 200, verbose=True):
    plateaus = initial_plateaus(ref, plateaus_target)
    model = Model(plateaus, float(ref["psi"][0]), (float(ref["x"][0]), float(ref["y"][0])))
    sel = slice(0, None, 5)
    args = (model, ref["s"][sel], ref["x"][sel], ref["y"][sel], ref["psi"][sel], ref["length"])
    lo, hi = model.bounds()
    p = np.clip(model.p0, lo + 1e-9, hi - 1e-9)
    # stage 1: heading profile (robust, nearly linear in the parameters)
    res = least_squares(residuals, p, bounds=(lo, hi), args=args + (0.0, 200.0), x_scale="jac",
                        xtol=1e-10, ftol=1e-10, max_nfev=max_nfev // 2)
    p = res.x
    # stage 2: positions (plus a little heading to keep the corners' shapes)
    res = least_squares(residuals, p, bounds=(lo, hi), args=args + (1.0, 20.0), x_scale="jac",
                        xtol=1e-10, ftol=1e-10, max_nfev=max_nfev)
    p = res.x
    if verbose:
        r = residuals(p, *args, 1.0, 0.0)[:-4].reshape(2, -1)
        d = np.hypot(r[0], r[1])
        print(f"# fit: {model.m} plateaus, {len(p)} parameters, positional error mean {d.mean():.2f} m, max {d.max():.2f} m",
              file=sys.stderr)
    return model, p


# ---------------------------------------------------------------- output
def corner_name(track: str | None, s_mid: float) -> str | None:
    for name, a, b in CORNERS.get(track or "", []):
        if a <= s_mid < b:
            return name
    return None


def fmt(v: float, nd: int) -> str:
    txt = f"{v:.{nd}f}"
    return txt.rstrip("0").rstrip(".") if "." in txt else txt


def layout_text(model: Model, p, ref, track: str | None) -> tuple[str, list]:
    ln, cl, k = model.unpack(p)
    lines = [f"start: {{x: {fmt(ref['x'][0], 2)}, y: {fmt(ref['y'][0], 2)}, heading_deg: {fmt(math.degrees(ref['psi'][0]), 3)}}}",
             "layout:"]
    s = 0.0
    corners = []
    last_name = None
    for i in range(model.m):
        mid = s + 0.5 * ln[i]
        name = corner_name(track, mid)
        if model.kind[i] == "straight":
            body = f"straight: {fmt(ln[i], 1)}"
        else:
            radius = abs(1.0 / k[i])
            angle = math.degrees(ln[i] * k[i])
            body = f"arc: {{radius: {fmt(radius, 1)}, angle: {fmt(angle, 2)}}}"
        first = bool(name) and name != last_name
        if first:
            lines.append(f"  # --- {name} ---")
            corners.append({"name": name, "s": round(s, 0)})
        last_name = name or last_name
        lines.append(f"  - {{{body}" + (f", name: \"{name}\"}}" if first else "}"))
        lines.append(f"  - clothoid: {fmt(cl[i], 1)}")
        s += ln[i] + cl[i]
    return "\n".join(lines) + "\n", corners


def check_with_loader(text: str, ref, name: str):
    """Build the track through the project's loader and measure it as the requirement does."""
    import yaml
    from pixelracer.sim.track import Track
    sys.path.insert(0, "/work/shared/tools")
    from track_shape_error import shape_error
    desc = yaml.safe_load(text)
    desc.update({"name": name, "width": {"left": 5.0, "right": 5.0}})
    track = Track.from_description(desc, "<fit>")
    s = np.arange(0.0, track.length, 5.0)
    ours = track.sample(s)[:, :2]
    err = shape_error(ours, ref["xy"])
    print(f"# loader: length {track.length:.1f} m (reference {ref['length']:.1f} m); "
          f"length error {100 * err[0]:+.2f} %, mean distance {err[1]:.1f} m, max distance {err[2]:.1f} m",
          file=sys.stderr)
    return err


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("reference", type=Path)
    ap.add_argument("--track", help="corner-name table to use (monza, spa)")
    ap.add_argument("--plateaus", type=int, default=None, help="target number of straights+arcs")
    ap.add_argument("--max-nfev", type=int, default=200, help="least-squares evaluations (stage 2)")
    ap.add_argument("--update", type=Path, help="track YAML whose fitted block is replaced")
    a = ap.parse_args(argv)
    track = a.track or a.reference.stem.lower()
    ref = load_reference(a.reference)
    target = a.plateaus or max(20, int(ref["length"] / 120))
    model, p = fit(ref, target, a.max_nfev)
    text, corners = layout_text(model, p, ref, track)
    check_with_loader(text, ref, track)
    block = f"{BEGIN}\n{text}{END}\n"
    if a.update:
        old = a.update.read_text()
        pat = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END) + "\n?", re.S)
        if not pat.search(old):
            sys.exit(f"{a.update}: no fitted-layout markers found")
        a.update.write_text(pat.sub(lambda _: block, old))
        print(f"# updated {a.update}", file=sys.stderr)
    else:
        sys.stdout.write(block)


if __name__ == "__main__":
    main()
