# Dodge Viper GTS '02 -- one of the paper's generalisation cars.
# Published: 1,569 kg, 448 bhp (454 PS) @ 5,000-5,200 rpm, about 664 N m @ 3,700-4,000 rpm, 8.0 L V10,
# FR RWD, 6 speeds, wheelbase 2,443 mm, track 1,519 / 1,547 mm, 275/35 R18 front, 335/30 R18 rear.
full_name: "Dodge Viper GTS '02"
mass_kg: 1569
weight_front: 0.50
cg_height_m: 0.47
wheelbase_m: 2.443
track_front_m: 1.519
track_rear_m: 1.547
yaw_inertia_kgm2: 2500
body: {length_m: 4.49, width_m: 1.92}
engine:
  torque_curve: [[800, 350], [2000, 560], [3000, 640], [3850, 664], [4500, 650], [5100, 625], [5700, 560], [6200, 430]]
  idle_rpm: 800
  redline_rpm: 6000
  inertia_kgm2: 0.25
  engine_brake_nm: 80
gearbox:
  ratios: [2.66, 1.78, 1.30, 1.00, 0.74, 0.50]
  final_drive: 3.07
  efficiency: 0.89
  shift_time_s: 0.18
  shift_up_rpm: 5800
  shift_down_rpm: 3300
drivetrain: {layout: RWD, tcs: true, lsd_nm_per_rad_s: 120}
brakes: {max_force_n: 26000, front_bias: 0.62, abs: true}
steering: {lock_deg: 22}
aero: {cda_m2: 0.72, cla_m2: 0.10, front_balance: 0.45}
wheels: {radius_front_m: 0.330, radius_rear_m: 0.330, inertia_kgm2: 1.5}
suspension: {roll_front_share: 0.55, load_lag_s: 0.07}
estimates: [weight_front, cg_height_m, yaw_inertia_kgm2, engine.torque_curve (between published points), gearbox, drivetrain,
            brakes, steering.lock_deg, aero, wheels, suspension, body]
