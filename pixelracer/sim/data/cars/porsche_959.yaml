# Porsche 959 '87 -- one of the paper's generalisation cars.
# Published: 1,450 kg, 450 PS @ 6,500 rpm, 500 N m @ 5,500 rpm, rear-engine AWD (variable split),
# 40:60, 6 speeds, 317 km/h, 0-100 km/h 3.9 s, wheelbase 2,272 mm.
full_name: "Porsche 959 '87"
mass_kg: 1450
weight_front: 0.40
cg_height_m: 0.50
wheelbase_m: 2.272
track_front_m: 1.504
track_rear_m: 1.550
yaw_inertia_kgm2: 2100
body: {length_m: 4.26, width_m: 1.84}
engine:
  torque_curve: [[900, 180], [2500, 300], [4000, 420], [5500, 500], [6500, 485], [7300, 420], [7800, 330]]
  idle_rpm: 900
  redline_rpm: 7300
  inertia_kgm2: 0.16
  engine_brake_nm: 50
gearbox:
  ratios: [3.50, 2.06, 1.41, 1.12, 0.92, 0.75]
  final_drive: 3.44
  efficiency: 0.88
  shift_time_s: 0.15
  shift_up_rpm: 7100
  shift_down_rpm: 4200
drivetrain: {layout: AWD, tcs: true, front_share: 0.35, lsd_nm_per_rad_s: 100}
brakes: {max_force_n: 24000, front_bias: 0.62, abs: true}
steering: {lock_deg: 22}
aero: {cda_m2: 0.59, cla_m2: 0.05, front_balance: 0.45}
wheels: {radius_front_m: 0.315, radius_rear_m: 0.325, inertia_kgm2: 1.2}
suspension: {roll_front_share: 0.52, load_lag_s: 0.07}
estimates: [cg_height_m, track_front_m, track_rear_m, yaw_inertia_kgm2, engine.torque_curve (between published points), engine.redline_rpm,
            gearbox, drivetrain, brakes, steering.lock_deg, aero, wheels, suspension, body]
