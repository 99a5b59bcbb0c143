# Ferrari 330 P4 '67 -- the paper's Monza car.
# Published: 792 kg, 455 PS @ 7,900 rpm, 523 N m @ 6,000 rpm, 4.0 L V12, mid-engine RWD, 39:61,
# 5 speeds, about 320 km/h; wheelbase about 2,400 mm, track about 1,488 / 1,450 mm (est.).
full_name: "Ferrari 330 P4 '67"
mass_kg: 792
weight_front: 0.39
cg_height_m: 0.34
wheelbase_m: 2.40
track_front_m: 1.488
track_rear_m: 1.450
yaw_inertia_kgm2: 950
body: {length_m: 4.18, width_m: 1.81}
engine:
  torque_curve: [[1000, 250], [3000, 380], [4500, 470], [6000, 523], [7000, 455], [7900, 405], [8500, 350], [9000, 250]]
  idle_rpm: 1100
  redline_rpm: 8500
  inertia_kgm2: 0.12
  engine_brake_nm: 50
gearbox:
  ratios: [2.50, 1.76, 1.36, 1.10, 0.93]
  final_drive: 3.30
  efficiency: 0.91
  shift_time_s: 0.12
  shift_up_rpm: 8300
  shift_down_rpm: 5200
drivetrain: {layout: RWD, tcs: true, lsd_nm_per_rad_s: 120}
brakes: {max_force_n: 22000, front_bias: 0.60, abs: true}
steering: {lock_deg: 20}
aero: {cda_m2: 0.62, cla_m2: 0.70, front_balance: 0.42}
wheels: {radius_front_m: 0.305, radius_rear_m: 0.325, inertia_kgm2: 1.1}
suspension: {roll_front_share: 0.50, load_lag_s: 0.05}
estimates: [cg_height_m, yaw_inertia_kgm2, engine.torque_curve (between published points), engine.inertia_kgm2,
            engine.engine_brake_nm, gearbox, drivetrain.lsd_nm_per_rad_s, brakes, steering.lock_deg, aero,
            wheels, suspension, body]
