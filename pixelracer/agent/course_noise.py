"""A privileged actor's course points as a driver who is not sure where the car is would see them.

The vision student imitates its privileged teacher from 64x64 pixels, which place the car on the
road to within a fraction of a metre sideways and a few metres along it. A teacher that reads the
course points exactly can drive a line whose right action changes within that error (a turn-in
point, a kerb), and a student that cannot see the error cannot imitate it: the imitation gap of an
expert that knows more than its student (Walsman et al., "Impossibly good experts", 2022).

`perturb_course` moves the course points of each sample by one random error in the car's own
position and heading: a lateral and a longitudinal offset and a yaw angle, Gaussian and independent
per sample. The learner gives the actor these points in its update and the critics the exact ones
(`AgentConfig.actor_course_noise_*`), so the actor learns the action that is best over the
positions its view allows, and keeps the margins that a driver who sees less needs.
"""
from __future__ import annotations

import math

import torch

COURSE_XYZ = 3   # the course vector is (left, centre, right) x 59 points x (x, y, z) in the car frame


def perturb_course(course: torch.Tensor, lat_std_m: float, long_std_m: float, yaw_std_deg: float,
                   generator: torch.Generator | None = None) -> torch.Tensor:
    """(B, 3 x 59 x 3) course points seen from a car displaced by a random error per sample.

    Each sample's points are rotated in the car's ground plane by an angle ~ N(0, yaw_std_deg) and
    shifted by (dx, dy) with dx ~ N(0, long_std_m) along the car's axis and dy ~ N(0, lat_std_m)
    across it; heights are kept. All stds 0 returns `course` itself.
    """
    if course.dim() != 2 or course.shape[1] % COURSE_XYZ:
        raise ValueError(f"course points must be (batch, 3 x points), got shape {tuple(course.shape)}")
    if min(lat_std_m, long_std_m, yaw_std_deg) < 0:
        raise ValueError("the course noise's stds must be >= 0, got "
                         f"lat {lat_std_m}, long {long_std_m}, yaw {yaw_std_deg}")
    if lat_std_m == 0 and long_std_m == 0 and yaw_std_deg == 0:
        return course
    noise = torch.randn(course.shape[0], 3, generator=generator, device=course.device, dtype=course.dtype)
    return displace_course(course, noise[:, 0:1] * long_std_m, noise[:, 1:2] * lat_std_m,
                           noise[:, 2:3] * math.radians(yaw_std_deg))


def displace_course(course: torch.Tensor, dx: torch.Tensor, dy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """(B, 3 x P) car-frame points rotated by yaw (B, 1; rad, counter-clockwise) in the ground plane,
    then shifted by (dx, dy) (B, 1 each; m, forward and left); heights kept.

    A car turned by -yaw sees the points rotated by yaw, and a car moved by (-dx, -dy) sees them
    shifted by (dx, dy) (tests/test_course_noise.py checks both against the env's course points)."""
    pts = course.reshape(course.shape[0], -1, COURSE_XYZ)
    x, y = pts[..., 0], pts[..., 1]
    c, s = torch.cos(yaw).to(course.dtype), torch.sin(yaw).to(course.dtype)
    moved = torch.stack((c * x - s * y + dx.to(course.dtype), s * x + c * y + dy.to(course.dtype), pts[..., 2]), dim=-1)
    return moved.reshape(course.shape)
