# Test fixture, not a shipped compound: sport medium as it was before its GT7 calibration (peak
# friction 1.20, the real road tyre's level; the shipped one is 1.45). With tests/data/quick_shift_4c.yaml
# it keeps the CI-sized learning tests on the task they were measured on (see that file).
full_name: Sport Medium, road level (test)
mu: 1.20
C: 1.45
E: 0.40
peak_slip_ratio: 0.12
peak_slip_angle_deg: 8.0
load_sensitivity: 0.08
nominal_load: 3000.0
rolling_resistance: 0.013
