# Lamborghini Countach 25th Anniversary '88 -- one of the paper's generalisation cars.
# Published: about 1,490 kg, 455 PS, about 418-500 N m (sources differ), 5.2 L V12, MR RWD, 5 speeds,
# 295 km/h, wheelbase about 2,500 mm, 225/50 ZR15 front, 345/35 ZR15 rear.
full_name: "Lamborghini Countach 25th Anniversary '88"
mass_kg: 1490
weight_front: 0.42
cg_height_m: 0.46
wheelbase_m: 2.50
track_front_m: 1.536
track_rear_m: 1.606
yaw_inertia_kgm2: 2300
body: {length_m: 4.14, width_m: 2.00}
engine:
  torque_curve: [[1000, 250], [2500, 360], [4000, 440], [5200, 500], [6200, 480], [7000, 460], [7500, 400], [8000, 300]]
  idle_rpm: 1000
  redline_rpm: 7500
  inertia_kgm2: 0.20
  engine_brake_nm: 60
gearbox:
  ratios: [2.23, 1.63, 1.24, 0.97, 0.79]
  final_drive: 4.09
  efficiency: 0.89
  shift_time_s: 0.20
  shift_up_rpm: 7300
  shift_down_rpm: 4600
drivetrain: {layout: RWD, tcs: true, lsd_nm_per_rad_s: 80}
brakes: {max_force_n: 22000, front_bias: 0.60, abs: false}
steering: {lock_deg: 20}
aero: {cda_m2: 0.80, cla_m2: 0.10, front_balance: 0.45}
wheels: {radius_front_m: 0.305, radius_rear_m: 0.320, inertia_kgm2: 1.3}
suspension: {roll_front_share: 0.52, load_lag_s: 0.07}
estimates: [mass_kg, weight_front, cg_height_m, track_front_m, track_rear_m, yaw_inertia_kgm2, engine.torque_curve, gearbox,
            drivetrain, brakes, steering.lock_deg, aero, wheels, suspension, body]
