"""Vehicle dynamics, walls and lap timing: the numba kernels that advance a batch of cars.

Model (per car, integrated at 60 Hz x `substeps`):
- planar chassis with longitudinal, lateral and yaw freedom; four tyre contact points;
- combined-slip Magic Formula tyres (see data/tyres.yaml) with load sensitivity, per-surface grip;
- quasi-static longitudinal and lateral load transfer through a first-order lag (suspension),
  roll stiffness split front/rear, aero downforce split by the aero balance, wheel lift;
- elevation: gravity along the local slope and banking, and the normal load changed by the
  vertical curvature of the road (compressions load the tyres, crests unload them);
- aero drag, rolling resistance and soft-ground drag per surface;
- four wheel-spin states, solved semi-implicitly (secant tyre stiffness), so wheelspin and lock-up
  behave from standstill to top speed; engine inertia reflected through the engaged gear;
- engine torque curve, rev limiter, engine braking, slipping clutch below the launch rpm, automatic
  gearbox with a torque cut while shifting, final drive, RWD/FWD/AWD with a viscous LSD;
- brakes with front/rear bias and an optional ABS holding each wheel below its peak slip;
- steering angle at the road wheels, interpolated linearly across the frames of a control step;
- walls as lateral limits along the lap, checked every substep at the four body corners: the car
  is pushed out and an impulse with restitution and friction is applied at the contact corner.
  The car's track position comes from a windowed projection on the centre line, so no speed can
  carry it through a wall;
- timing: progress along the centre line with the wrap-around handled, laps counted on a forward
  crossing of the line only after a whole lap of continuous progress (cutting across the infield or
  reversing over the line never counts), three sectors, off-course time (at least three tyres
  beyond the track limits, curbs counting as inside), wall-contact time, lap validity.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import track_kernels as tk
from .car import (P_A, P_ABS, P_AERO_FRONT, P_B, P_BRAKE_BIAS, P_BRAKE_F, P_CDA, P_CLA, P_DOWN,
                  P_EFF, P_ENG_BRAKE, P_ENG_I, P_FINAL, P_FRONT_SHARE, P_H, P_IDLE, P_IZ, P_LAYOUT,
                  P_LEN, P_LOAD_LAG, P_LOCK, P_LSD, P_MASS, P_NCURVE, P_NGEARS, P_REDLINE, P_RF, P_ROLL_FRONT,
                  P_RR, P_SHIFT_T, P_TCS, P_TF, P_TR, P_UP, P_WHEEL_I, P_WID, S_DRAG, S_GRIP, S_ROLL, T_AP,
                  T_B, T_C, T_E, T_FZ0, T_KP, T_LS, T_MU, T_RR)
from .state import (ST_AX, ST_AXF, ST_AY, ST_AYF, ST_AZ, ST_BRAKE, ST_GEAR, ST_IN_WALL, ST_LAP_PROGRESS,
                    ST_LAP_START, ST_LAP_VALID, ST_LAPS, ST_LAST_LAP, ST_LAST_S1, ST_LAST_S2, ST_LAST_S3,
                    ST_LAST_VALID, ST_N, ST_NEXT_SECTOR, ST_OFF_TIME, ST_PITCH, ST_PITCH_RATE, ST_PROGRESS,
                    ST_R, ST_ROLL, ST_ROLL_RATE, ST_RPM, ST_S, ST_SHIFT, ST_SLIP_MAX, ST_SPLIT1, ST_SPLIT2,
                    ST_STEER, ST_THROTTLE, ST_TIME, ST_TIMING, ST_TYRES_OFF, ST_VX, ST_VY, ST_W_FL,
                    ST_WALL_HITS, ST_WALL_TIME, ST_X, ST_Y, ST_YAW, ST_Z)

GRAVITY = 9.81
AIR_DENSITY = 1.2
V_LOW = 3.0            # m/s: slip denominators never go below this (low-speed regularisation)
WALL_RESTITUTION = 0.25
WALL_FRICTION = 0.35
LAUNCH_RPM_FRACTION = 0.42  # slipping-clutch rpm at full throttle, as a fraction of the redline
ABS_SLIP_FRACTION = 0.55    # ABS holds each wheel at this fraction of the tyre peak slip (real ABS cycles below the peak)
TCS_SLIP_FRACTION = 1.0    # traction control holds driven wheels at the tyre's peak slip ratio
MAX_WHEEL_SPEED = 600.0     # rad/s, a hard guard far above any car's top speed
FRAME_HZ = 60.0


@njit(cache=True, inline="always")
def engine_torque(rpm, curve_rpm, curve_nm, ncurve):
    """Full-throttle torque (N m) at rpm from the piecewise-linear curve (flat beyond its ends)."""
    if rpm <= curve_rpm[0]:
        return curve_nm[0]
    for k in range(1, ncurve):
        if rpm <= curve_rpm[k]:
            f = (rpm - curve_rpm[k - 1]) / (curve_rpm[k] - curve_rpm[k - 1])
            return curve_nm[k - 1] + f * (curve_nm[k] - curve_nm[k - 1])
    return curve_nm[ncurve - 1]


@njit(cache=True, inline="always")
def magic_formula(rho, B, C, E):
    """Normalised Magic Formula sin(C atan(B rho - E (B rho - atan(B rho)))) for rho >= 0."""
    br = B * rho
    return math.sin(C * math.atan(br - E * (br - math.atan(br))))


@njit(cache=True, inline="always")
def tyre_forces(kappa, tan_alpha, fz, grip, tyre):
    """Combined-slip tyre forces (Fx, Fy) in the wheel frame and the secant stiffness dFx/dkappa.

    Fy opposes the lateral slip velocity; the secant stiffness Fx/kappa is what the semi-implicit
    wheel-speed update uses (always positive, so the update is stable at any slip).
    """
    if fz <= 0.0:
        return 0.0, 0.0, 0.0
    mu = tyre[T_MU] * (1.0 - tyre[T_LS] * (fz - tyre[T_FZ0]) / tyre[T_FZ0])
    if mu < 0.5 * tyre[T_MU]:
        mu = 0.5 * tyre[T_MU]
    d = mu * grip * fz
    sx = kappa / tyre[T_KP]
    sy = tan_alpha / tyre[T_AP]
    rho = math.sqrt(sx * sx + sy * sy)
    if rho < 1e-9:
        return 0.0, 0.0, d * tyre[T_B] * tyre[T_C] / tyre[T_KP]
    f_over_rho = d * magic_formula(rho, tyre[T_B], tyre[T_C], tyre[T_E]) / rho
    return f_over_rho * sx, -f_over_rho * sy, f_over_rho / tyre[T_KP]


@njit(cache=True, inline="always")
def _track_frame(geom, ds, length, s):
    """Heading, slope, vertical curvature and bank of the centre line at s."""
    tx = tk.interp_col(geom, ds, length, s, tk.TX)
    ty = tk.interp_col(geom, ds, length, s, tk.TY)
    return (math.atan2(ty, tx), tk.interp_col(geom, ds, length, s, tk.SLOPE),
            tk.interp_col(geom, ds, length, s, tk.VCURV), tk.interp_col(geom, ds, length, s, tk.BANK))


@njit(cache=True)
def _auto_shift(st, rpm_wheels, cp, dt):
    gear = int(st[ST_GEAR])
    if st[ST_SHIFT] > 0.0:
        st[ST_SHIFT] -= dt
        return
    ngears = int(cp[P_NGEARS])
    if rpm_wheels > cp[P_UP] and gear < ngears - 1:
        st[ST_GEAR] = gear + 1
        st[ST_SHIFT] = cp[P_SHIFT_T]
    elif rpm_wheels < cp[P_DOWN] and gear > 0:
        st[ST_GEAR] = gear - 1
        st[ST_SHIFT] = 0.5 * cp[P_SHIFT_T]


@njit(cache=True)
def _wall_contact(st, geom, ds, length, cp, s, lat, dpsi, psi_t):
    """Resolve wall penetration of the body's four corners; returns (new lat, contact?)."""
    half_l = 0.5 * cp[P_LEN]
    half_w = 0.5 * cp[P_WID]
    sd, cd = math.sin(dpsi), math.cos(dpsi)
    best_pen, best_side, best_cx, best_cy = 0.0, 0, 0.0, 0.0
    for ix in range(2):
        cx = half_l if ix == 0 else -half_l
        for iy in range(2):
            cy = half_w if iy == 0 else -half_w
            n_c = lat + cx * sd + cy * cd
            s_c = s + cx * cd - cy * sd
            pen_l = n_c - tk.interp_col(geom, ds, length, s_c, tk.WALL_L)
            pen_r = -n_c - tk.interp_col(geom, ds, length, s_c, tk.WALL_R)
            if pen_l > best_pen:
                best_pen, best_side, best_cx, best_cy = pen_l, 1, cx, cy
            if pen_r > best_pen:
                best_pen, best_side, best_cx, best_cy = pen_r, -1, cx, cy
    if best_side == 0:
        return lat, False
    # inward wall normal in world: towards the centre line
    nwx = -(-math.sin(psi_t)) * best_side
    nwy = -(math.cos(psi_t)) * best_side
    st[ST_X] += best_pen * nwx
    st[ST_Y] += best_pen * nwy
    lat -= best_side * best_pen
    yaw = st[ST_YAW]
    cyaw, syaw = math.cos(yaw), math.sin(yaw)
    nbx = nwx * cyaw + nwy * syaw
    nby = -nwx * syaw + nwy * cyaw
    vcx = st[ST_VX] - st[ST_R] * best_cy
    vcy = st[ST_VY] + st[ST_R] * best_cx
    vn = vcx * nbx + vcy * nby
    if vn < 0.0:
        m = cp[P_MASS]
        iz = cp[P_IZ]
        rn = best_cx * nby - best_cy * nbx
        jn = -(1.0 + WALL_RESTITUTION) * vn / (1.0 / m + rn * rn / iz)
        tbx, tby = -nby, nbx
        vt = vcx * tbx + vcy * tby
        rt = best_cx * tby - best_cy * tbx
        jt = -vt / (1.0 / m + rt * rt / iz)
        jmax = WALL_FRICTION * jn
        if jt > jmax:
            jt = jmax
        elif jt < -jmax:
            jt = -jmax
        st[ST_VX] += (jn * nbx + jt * tbx) / m
        st[ST_VY] += (jn * nby + jt * tby) / m
        st[ST_R] += (rn * jn + rt * jt) / iz
        if vn < -1.0:
            st[ST_WALL_HITS] += 1.0
    return lat, True


@njit(cache=True)
def _timing(st, s_old, s_new, dt, length, sectors, speed):
    """Progress, line crossings, laps and sectors for one substep."""
    dsr = tk.wrap_ds(s_new - s_old, length)
    plausible = speed * dt * 3.0 + 0.5
    d_prog = dsr if abs(dsr) <= plausible else 0.0
    st[ST_PROGRESS] += d_prog
    t_before = st[ST_TIME]
    if d_prog > 0.0 and s_old + d_prog >= length:
        frac = (length - s_old) / d_prog
        t_cross = t_before + frac * dt
        if st[ST_TIMING] > 0.5 and st[ST_LAP_PROGRESS] + frac * d_prog >= length - max(10.0, 0.01 * length):
            lap = t_cross - st[ST_LAP_START]
            st[ST_LAST_LAP] = lap
            st[ST_LAST_S1] = st[ST_SPLIT1]
            st[ST_LAST_S2] = st[ST_SPLIT2] - st[ST_SPLIT1]
            st[ST_LAST_S3] = lap - st[ST_SPLIT2]
            st[ST_LAST_VALID] = st[ST_LAP_VALID]
            st[ST_LAPS] += 1.0
        st[ST_TIMING] = 1.0
        st[ST_LAP_START] = t_cross
        st[ST_LAP_PROGRESS] = (1.0 - frac) * d_prog
        st[ST_LAP_VALID] = 1.0
        st[ST_NEXT_SECTOR] = 0.0
        st[ST_SPLIT1] = 0.0
        st[ST_SPLIT2] = 0.0
    else:
        st[ST_LAP_PROGRESS] += d_prog
    if st[ST_TIMING] > 0.5 and d_prog > 0.0:
        k = int(st[ST_NEXT_SECTOR])
        if k < 2 and st[ST_LAP_PROGRESS] >= sectors[k]:
            over = (st[ST_LAP_PROGRESS] - sectors[k]) / d_prog
            t_split = t_before + (1.0 - min(over, 1.0)) * dt - st[ST_LAP_START]
            if k == 0:
                st[ST_SPLIT1] = t_split
            else:
                st[ST_SPLIT2] = t_split
            st[ST_NEXT_SECTOR] = k + 1.0


@njit(cache=True, inline="always")
def _wheel_speed(omega, vl, denom, k_sec, t_drive, t_brake, inertia, radius, kp, lat_slip, dt, abs_on, tcs_on):
    """New wheel speed: drive torque and tyre reaction (semi-implicit, secant stiffness), brakes,
    then the ABS and traction-control limits.

    lat_slip is the wheel's normalised lateral slip (tan(alpha) / tan(peak angle)); ABS and traction
    control both keep the combined slip under the peak, so a wheel already sliding sideways gets
    no more brake or drive slip (as stability-aware ABS and traction control do), instead of the
    longitudinal peak alone, which would leave a cornering tyre no lateral grip."""
    c = radius * k_sec / denom
    new_w = (inertia * omega / dt + t_drive + c * vl) / (inertia / dt + c * radius)
    dw = t_brake * dt / inertia
    before = new_w
    if new_w > dw:
        new_w -= dw
    elif new_w < -dw:
        new_w += dw
    else:
        new_w = 0.0
    room = 1.0 - lat_slip * lat_slip
    room = math.sqrt(room) if room > 0.0 else 0.0
    if abs_on and vl > 1.0:
        w_min = vl * (1.0 - ABS_SLIP_FRACTION * kp * room) / radius
        if new_w < w_min:
            new_w = min(before, w_min)
    if tcs_on and t_drive > 0.0:
        w_max = (vl + TCS_SLIP_FRACTION * kp * room * denom) / radius
        if new_w > w_max:
            new_w = max(w_max, min(omega, new_w))
    if new_w > MAX_WHEEL_SPEED:
        new_w = MAX_WHEEL_SPEED
    elif new_w < -MAX_WHEEL_SPEED:
        new_w = -MAX_WHEEL_SPEED
    return new_w


@njit(cache=True)
def _substep(st, steer, throttle, brake, dt, cp, curve_rpm, curve_nm, gears, tyre_f, tyre_r,
             geom, ds, length, surf, sectors, k_secant, lat_slips):
    m = cp[P_MASS]
    a, b, h = cp[P_A], cp[P_B], cp[P_H]
    wb = a + b
    tf, tr = cp[P_TF], cp[P_TR]
    vx, vy, r, yaw = st[ST_VX], st[ST_VY], st[ST_R], st[ST_YAW]
    s, lat = st[ST_S], st[ST_N]
    psi_t, slope, vcurv, bank = _track_frame(geom, ds, length, s)
    dpsi = yaw - psi_t
    sdp, cdp = math.sin(dpsi), math.cos(dpsi)

    # ---- gravity and normal load on the sloped, banked road ----
    tb = math.tan(bank)
    gx = slope * math.cos(psi_t) - tb * math.sin(psi_t)
    gy = slope * math.sin(psi_t) + tb * math.cos(psi_t)
    cyaw, syaw = math.cos(yaw), math.sin(yaw)
    grade_x = gx * cyaw + gy * syaw
    grade_y = -gx * syaw + gy * cyaw
    inv_norm = 1.0 / math.sqrt(1.0 + grade_x * grade_x + grade_y * grade_y)
    f_grav_x = -m * GRAVITY * grade_x * inv_norm
    f_grav_y = -m * GRAVITY * grade_y * inv_norm
    v_along = vx * cdp - vy * sdp
    g_n = GRAVITY * inv_norm + v_along * v_along * vcurv * cdp * cdp
    if g_n < 0.0:
        g_n = 0.0
    q = 0.5 * AIR_DENSITY * vx * vx
    downforce = q * cp[P_CLA]
    fz_front = m * g_n * b / wb + downforce * cp[P_AERO_FRONT]
    fz_rear = m * g_n * a / wb + downforce * (1.0 - cp[P_AERO_FRONT])
    d_long = m * st[ST_AXF] * h / wb
    fz_front -= d_long
    fz_rear += d_long
    d_lat = m * st[ST_AYF] * h
    d_front = d_lat * cp[P_ROLL_FRONT] / tf
    d_rear = d_lat * (1.0 - cp[P_ROLL_FRONT]) / tr
    fz = (max(0.5 * fz_front - d_front, 0.0), max(0.5 * fz_front + d_front, 0.0),
          max(0.5 * fz_rear - d_rear, 0.0), max(0.5 * fz_rear + d_rear, 0.0))

    # ---- drivetrain ----
    gear = int(st[ST_GEAR])
    ratio = gears[gear] * cp[P_FINAL]
    layout = int(cp[P_LAYOUT])
    front_share = cp[P_FRONT_SHARE]
    w = (st[ST_W_FL], st[ST_W_FL + 1], st[ST_W_FL + 2], st[ST_W_FL + 3])
    if layout == 0:
        w_drive = 0.5 * (w[2] + w[3])
    elif layout == 1:
        w_drive = 0.5 * (w[0] + w[1])
    else:
        w_drive = front_share * 0.5 * (w[0] + w[1]) + (1.0 - front_share) * 0.5 * (w[2] + w[3])
    rpm_wheels = w_drive * ratio * 60.0 / (2.0 * math.pi)
    _auto_shift(st, rpm_wheels, cp, dt)
    gear = int(st[ST_GEAR])
    ratio = gears[gear] * cp[P_FINAL]
    rpm_wheels = w_drive * ratio * 60.0 / (2.0 * math.pi)
    idle, redline = cp[P_IDLE], cp[P_REDLINE]
    launch = idle + throttle * (LAUNCH_RPM_FRACTION * redline - idle)
    clutch_locked = rpm_wheels >= launch
    rpm = rpm_wheels if clutch_locked else launch
    if rpm < idle:
        rpm = idle
    st[ST_RPM] = rpm
    if st[ST_SHIFT] > 0.0 or rpm_wheels >= redline:
        t_engine = 0.0
    else:
        t_engine = throttle * engine_torque(rpm, curve_rpm, curve_nm, int(cp[P_NCURVE]))
        if rpm_wheels > idle:
            t_engine -= (1.0 - throttle) * cp[P_ENG_BRAKE] * rpm_wheels / redline
    t_axle = t_engine * ratio * (cp[P_EFF] if t_engine > 0.0 else 1.0)
    share = (front_share, 1.0 - front_share)
    n_driven = 4.0 if layout == 2 else 2.0
    i_engine = cp[P_ENG_I] * ratio * ratio / n_driven if clutch_locked else 0.0

    # ---- tyres ----
    delta = steer
    xw = (a, a, -b, -b)
    yw = (0.5 * tf, -0.5 * tf, 0.5 * tr, -0.5 * tr)
    fbx = 0.0
    fby = 0.0
    mz = 0.0
    fbx_tyres = 0.0
    fby_tyres = 0.0
    tyres_off = 0
    slip_max = 0.0
    lsd = cp[P_LSD]
    for k in range(4):
        front = k < 2
        radius = cp[P_RF] if front else cp[P_RR]
        dk = delta if front else 0.0
        cdk, sdk = math.cos(dk), math.sin(dk)
        vwx = vx - r * yw[k]
        vwy = vy + r * xw[k]
        vl = vwx * cdk + vwy * sdk
        vt = -vwx * sdk + vwy * cdk
        denom = max(abs(vl), V_LOW)
        omega = w[k]
        kappa = (omega * radius - vl) / denom
        tan_alpha = vt / denom
        n_w = lat + xw[k] * sdp + yw[k] * cdp
        s_w = s + xw[k] * cdp - yw[k] * sdp
        lim_w, curb_w, runoff_code, wall_off, d_side = tk.side_profile(geom, ds, length, s_w, n_w)
        if d_side <= lim_w:
            code = tk.SURF_ASPHALT
        elif d_side <= lim_w + curb_w:
            code = tk.SURF_CURB
        else:
            tyres_off += 1
            code = int(runoff_code + 0.5) if d_side < wall_off else tk.SURF_WALL
        tyre = tyre_f if front else tyre_r
        fx, fy, k_sec = tyre_forces(kappa, tan_alpha, fz[k], surf[code, S_GRIP], tyre)
        roll = (tyre[T_RR] + surf[code, S_ROLL]) * fz[k] * math.tanh(vl / 0.3) + surf[code, S_DRAG] * fz[k] * 1e-3 * vl
        fx_w = fx - roll
        bx = fx_w * cdk - fy * sdk
        by = fx_w * sdk + fy * cdk
        fbx += bx
        fby += by
        fbx_tyres += fx * cdk - fy * sdk
        fby_tyres += fx * sdk + fy * cdk
        mz += xw[k] * by - yw[k] * bx
        slip = math.sqrt((kappa / tyre[T_KP]) ** 2 + (tan_alpha / tyre[T_AP]) ** 2)
        if slip > slip_max:
            slip_max = slip
        k_secant[k] = k_sec
        lat_slips[k] = tan_alpha / tyre[T_AP]

    # ---- chassis ----
    drag = q * cp[P_CDA] * (1.0 if vx >= 0.0 else -1.0)
    fx_tot = fbx - drag + f_grav_x
    fy_tot = fby + f_grav_y
    ax = fx_tot / m
    ay = fy_tot / m
    # the body frame turns with the car: rotate the velocity exactly (explicit Euler on the
    # r x v terms would add energy to a spinning car), then add the accelerations
    vx1 = vx + dt * ax
    vy1 = vy + dt * ay
    crd, srd = math.cos(r * dt), math.sin(r * dt)
    st[ST_VX] = crd * vx1 + srd * vy1
    st[ST_VY] = -srd * vx1 + crd * vy1
    st[ST_R] = r + dt * mz / cp[P_IZ]
    st[ST_YAW] = yaw + dt * st[ST_R]
    # wheels after the chassis, against the new contact-patch speeds: a wheel solved against the
    # old speed would lag the car and act as spurious inertia (hundreds of kg at low speed)
    for k in range(4):
        front = k < 2
        axle = 0 if front else 1
        radius = cp[P_RF] if front else cp[P_RR]
        dk = delta if front else 0.0
        vl = (st[ST_VX] - st[ST_R] * yw[k]) * math.cos(dk) + (st[ST_VY] + st[ST_R] * xw[k]) * math.sin(dk)
        denom = max(abs(vl), V_LOW)
        omega = w[k]
        mate = w[k + 1] if k % 2 == 0 else w[k - 1]
        t_drive = 0.5 * t_axle * share[axle]
        driven = share[axle] > 0.0
        if driven:
            t_drive -= lsd * (omega - mate)
        inertia = cp[P_WHEEL_I] + (i_engine if driven else 0.0)
        bias = cp[P_BRAKE_BIAS] if front else 1.0 - cp[P_BRAKE_BIAS]
        t_brake = 0.5 * brake * cp[P_BRAKE_F] * bias * radius
        kp = (tyre_f if front else tyre_r)[T_KP]
        st[ST_W_FL + k] = _wheel_speed(omega, vl, denom, k_secant[k], t_drive, t_brake, inertia, radius, kp,
                                       lat_slips[k], dt,
                                       brake > 0.0 and cp[P_ABS] > 0.5, driven and cp[P_TCS] > 0.5)
    c2, s2 = math.cos(st[ST_YAW]), math.sin(st[ST_YAW])
    st[ST_X] += dt * (st[ST_VX] * c2 - st[ST_VY] * s2)
    st[ST_Y] += dt * (st[ST_VX] * s2 + st[ST_VY] * c2)
    lag = cp[P_LOAD_LAG]
    alpha = 1.0 if lag <= dt else dt / lag
    st[ST_AXF] += alpha * (fbx_tyres / m - st[ST_AXF])
    st[ST_AYF] += alpha * (fby_tyres / m - st[ST_AYF])
    st[ST_AX] = ax
    st[ST_AY] = ay
    st[ST_AZ] = g_n - GRAVITY * inv_norm
    st[ST_SLIP_MAX] = slip_max

    # ---- track position, walls, accounting ----
    speed = math.sqrt(st[ST_VX] ** 2 + st[ST_VY] ** 2)
    s_new, lat_new, _ = tk.locate(geom, ds, length, st[ST_X], st[ST_Y], s, 2.0 + 2.0 * speed * dt)
    psi_new = math.atan2(tk.interp_col(geom, ds, length, s_new, tk.TY), tk.interp_col(geom, ds, length, s_new, tk.TX))
    lat_new, contact = _wall_contact(st, geom, ds, length, cp, s_new, lat_new, st[ST_YAW] - psi_new, psi_new)
    _timing(st, s, s_new, dt, length, sectors, speed)
    st[ST_S] = s_new
    st[ST_N] = lat_new
    st[ST_TYRES_OFF] = tyres_off
    st[ST_IN_WALL] = 1.0 if contact else 0.0
    if tyres_off >= 3:
        st[ST_OFF_TIME] += dt
        if st[ST_TIMING] > 0.5:
            st[ST_LAP_VALID] = 0.0
    if contact:
        st[ST_WALL_TIME] += dt
    st[ST_TIME] += dt


@njit(cache=True)
def _update_pose(st, geom, ds, length, dt_frame):
    """Elevation, pitch and roll of the car from the road under it (for rendering and the IMU)."""
    s, lat, yaw = st[ST_S], st[ST_N], st[ST_YAW]
    psi_t, slope, _, bank = _track_frame(geom, ds, length, s)
    tb = math.tan(bank)
    gx = slope * math.cos(psi_t) - tb * math.sin(psi_t)
    gy = slope * math.sin(psi_t) + tb * math.cos(psi_t)
    pitch = math.atan(gx * math.cos(yaw) + gy * math.sin(yaw))
    roll = math.atan(-gx * math.sin(yaw) + gy * math.cos(yaw))
    st[ST_PITCH_RATE] = (pitch - st[ST_PITCH]) / dt_frame
    st[ST_ROLL_RATE] = (roll - st[ST_ROLL]) / dt_frame
    st[ST_PITCH] = pitch
    st[ST_ROLL] = roll
    st[ST_Z] = tk.height_at(geom, ds, length, s, lat)


@njit(cache=True)
def step_cars(state, steer_target, throttle, brake, frames, substeps, cp, curve_rpm, curve_nm, gears,
              tyre_f, tyre_r, geom, ds, length, surf, sectors):
    """Advance every car by `frames` 60 Hz frames with the controls held (steering interpolated).

    steer_target: road-wheel angle (rad) reached at the end of the control step, clipped to the lock.
    throttle, brake: in [0, 1].
    """
    n = state.shape[0]
    dt = 1.0 / (FRAME_HZ * substeps)
    total = frames * substeps
    lock = cp[P_LOCK]
    k_secant = np.empty(4)
    lat_slips = np.empty(4)
    for i in range(n):
        st = state[i]
        target = min(max(steer_target[i], -lock), lock)
        start = st[ST_STEER]
        st[ST_THROTTLE] = throttle[i]
        st[ST_BRAKE] = brake[i]
        for f in range(frames):
            for k in range(substeps):
                j = f * substeps + k + 1
                steer = start + (target - start) * j / total
                st[ST_STEER] = steer
                _substep(st, steer, throttle[i], brake[i], dt, cp, curve_rpm, curve_nm, gears, tyre_f, tyre_r,
                         geom, ds, length, surf, sectors, k_secant, lat_slips)
            _update_pose(st, geom, ds, length, 1.0 / FRAME_HZ)
