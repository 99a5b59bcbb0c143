# Peugeot 205 Turbo 16 Evolution 2 '86 -- one of the paper's generalisation cars.
# Published: 910 kg, 455 PS @ 8,000 rpm, 490 N m @ 5,500 rpm, 1.8 L turbo, mid-engine AWD, 30:70,
# 5 speeds, about 260 km/h, wheelbase 2,540 mm.
full_name: "Peugeot 205 Turbo 16 Evolution 2 '86"
mass_kg: 910
weight_front: 0.30
cg_height_m: 0.48
wheelbase_m: 2.54
track_front_m: 1.44
track_rear_m: 1.43
yaw_inertia_kgm2: 1150
body: {length_m: 3.82, width_m: 1.70}
engine:
  torque_curve: [[1500, 150], [3000, 260], [4500, 420], [5500, 490], [7000, 450], [8000, 400], [8500, 330]]
  idle_rpm: 1200
  redline_rpm: 8500
  inertia_kgm2: 0.10
  engine_brake_nm: 40
gearbox:
  ratios: [2.67, 1.83, 1.38, 1.12, 0.93]
  final_drive: 3.90
  efficiency: 0.88
  shift_time_s: 0.12
  shift_up_rpm: 8300
  shift_down_rpm: 5600
drivetrain: {layout: AWD, tcs: true, front_share: 0.33, lsd_nm_per_rad_s: 100}
brakes: {max_force_n: 16000, front_bias: 0.56, abs: false}
steering: {lock_deg: 22}
aero: {cda_m2: 0.72, cla_m2: 0.15, front_balance: 0.40}
wheels: {radius_front_m: 0.300, radius_rear_m: 0.300, inertia_kgm2: 1.0}
suspension: {roll_front_share: 0.50, load_lag_s: 0.06}
estimates: [cg_height_m, track_front_m, track_rear_m, yaw_inertia_kgm2, engine.torque_curve (between published points), engine.redline_rpm,
            gearbox, drivetrain, brakes, steering.lock_deg, aero, wheels, suspension, body]
