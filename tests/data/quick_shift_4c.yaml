# Test fixture, not a shipped car: the Alfa Romeo 4C as it was before its GT7 calibration (shift time
# 0.05 s instead of 0.22 s). The CI-sized learning tests on the oval (tests/test_train_learning.py,
# tests/test_teacher_student.py) have a few thousand gradient steps; with the calibrated 0.22 s torque
# gap in every shift their policies stall (benchmarks/reference/README.md, 'GT7 calibration'), which
# tests the car, not the learner.
# Alfa Romeo 4C Launch Edition '14 -- the paper's Spa car.
# Published: 895 kg dry (about 940 kg running), 240 PS @ 6,000 rpm, 350 N m @ 2,100-4,000 rpm,
# mid-engine RWD, 40:60, 6-speed dual clutch, 258 km/h, 0-100 km/h 4.5 s, wheelbase 2,380 mm,
# track 1,640 / 1,605 mm, tyres 205/40 R18 front, 235/35 R19 rear.
full_name: "Alfa Romeo 4C Launch Edition '14"
mass_kg: 940
weight_front: 0.40
cg_height_m: 0.45
wheelbase_m: 2.38
track_front_m: 1.64
track_rear_m: 1.605
yaw_inertia_kgm2: 1250
body: {length_m: 3.99, width_m: 1.87}
engine:
  torque_curve: [[800, 150], [1500, 260], [2100, 350], [4000, 350], [5000, 322], [6000, 281], [6500, 250], [7000, 180]]
  idle_rpm: 850
  redline_rpm: 6500
  inertia_kgm2: 0.15
  engine_brake_nm: 40
gearbox:
  ratios: [3.82, 2.38, 1.67, 1.29, 1.00, 0.80]
  final_drive: 3.72
  efficiency: 0.90
  shift_time_s: 0.05
  shift_up_rpm: 6350
  shift_down_rpm: 3400
drivetrain: {layout: RWD, tcs: true, lsd_nm_per_rad_s: 60}
brakes: {max_force_n: 16000, front_bias: 0.62, abs: true}
steering: {lock_deg: 24}
aero: {cda_m2: 0.64, cla_m2: 0.10, front_balance: 0.40}
wheels: {radius_front_m: 0.310, radius_rear_m: 0.324, inertia_kgm2: 1.0}
suspension: {roll_front_share: 0.52, load_lag_s: 0.06}
estimates: [cg_height_m, yaw_inertia_kgm2, engine.torque_curve (between published points), engine.inertia_kgm2,
            engine.engine_brake_nm, gearbox.ratios, gearbox.final_drive, drivetrain.lsd_nm_per_rad_s,
            brakes, steering.lock_deg, aero, wheels.inertia_kgm2, suspension]
