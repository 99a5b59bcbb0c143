"""Plots of a reference: the racing line on the track map coloured by speed, the speed trace beneath."""
from __future__ import annotations

import numpy as np

from .reference import Reference


def plot_reference(ref: Reference, path: str) -> None:
    """Write a PNG: track limits, racing line coloured by the profile's speed (km/h), speed trace."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    track, line, prof = ref.track, ref.line, ref.profile
    fig, (ax_map, ax_v) = plt.subplots(2, 1, figsize=(8, 10), gridspec_kw={"height_ratios": [3, 1]})
    s = np.linspace(0.0, track.length, max(200, int(track.length / 2.0)))
    left, right = track.edges(s)
    for edge in (left, right):
        ax_map.plot(np.r_[edge[:, 0], edge[0, 0]], np.r_[edge[:, 1], edge[0, 1]], color="0.35", lw=0.7)
    pts = np.vstack([line.xy, line.xy[:1]])
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    kmh = prof.v * 3.6
    lc = LineCollection(segs, cmap="turbo", linewidths=2.0)
    lc.set_array(kmh)
    ax_map.add_collection(lc)
    start = track.sample(np.array([0.0]))[0]
    ax_map.plot(start[0], start[1], marker="s", color="k", ms=5)
    ax_map.set_aspect("equal")
    ax_map.autoscale()
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    fig.colorbar(lc, ax=ax_map, label="speed (km/h)", shrink=0.7)
    ax_map.set_title(f"{track.full_name or track.name}: {ref.car.full_name} on {ref.tyre.full_name}\n"
                     f"reference lap {ref.lap_time:.3f} s (minimum-curvature line, quasi-steady-state profile)", fontsize=9)
    ax_v.plot(line.u, kmh, color="tab:blue", lw=1.0, label="speed profile")
    ax_v.plot(line.u, np.minimum(prof.v_corner, prof.v_corner.min() * 0 + 130) * 3.6, color="0.7", lw=0.6,
              label="cornering limit")
    ax_v.set_ylim(0, kmh.max() * 1.1)
    ax_v.set_xlim(0, line.length)
    ax_v.set_xlabel("distance along the racing line (m)")
    ax_v.set_ylabel("speed (km/h)")
    ax_v.legend(loc="lower right", fontsize=8)
    ax_v.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
