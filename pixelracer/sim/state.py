"""Column layout of the batched car state: one float64 row per car.

Kept in its own module so that the kernels, the world and the layers above (env observations)
name the same columns. Car frame: x forward, y left, z up; world frame: x east, y north, z up.
"""

(ST_X, ST_Y, ST_YAW, ST_VX, ST_VY, ST_R,
 ST_W_FL, ST_W_FR, ST_W_RL, ST_W_RR,
 ST_STEER, ST_AXF, ST_AYF, ST_GEAR, ST_SHIFT, ST_RPM,
 ST_S, ST_N, ST_PROGRESS, ST_LAP_PROGRESS, ST_LAP_START, ST_LAP_VALID, ST_LAPS, ST_TIMING,
 ST_NEXT_SECTOR, ST_SPLIT1, ST_SPLIT2, ST_OFF_TIME, ST_WALL_TIME, ST_TIME, ST_TYRES_OFF, ST_IN_WALL,
 ST_THROTTLE, ST_BRAKE, ST_Z, ST_PITCH, ST_ROLL, ST_AX, ST_AY, ST_AZ, ST_PITCH_RATE, ST_ROLL_RATE,
 ST_LAST_LAP, ST_LAST_S1, ST_LAST_S2, ST_LAST_S3, ST_LAST_VALID, ST_WALL_HITS, ST_SLIP_MAX) = range(49)
NSTATE = 49

WHEELS = ("FL", "FR", "RL", "RR")

# a column name for each index, for debugging and info dicts
NAMES = {v: k[3:].lower() for k, v in dict(globals()).items() if k.startswith("ST_") and isinstance(v, int)}
