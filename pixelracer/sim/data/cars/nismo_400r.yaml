# NISMO 400R '95 -- the paper's Tokyo car.
# Published: about 1,550 kg, 400 PS @ 6,800 rpm, 469 N m @ 4,400 rpm, 2.8 L twin-turbo I6,
# AWD (ATTESA E-TS), 5 speeds, 0-100 km/h 3.8 s, over 300 km/h, wheelbase 2,720 mm, 275 tyres.
full_name: "NISMO 400R '95"
mass_kg: 1550
weight_front: 0.55
cg_height_m: 0.48
wheelbase_m: 2.72
track_front_m: 1.48
track_rear_m: 1.49
yaw_inertia_kgm2: 2700
body: {length_m: 4.68, width_m: 1.78}
engine:
  torque_curve: [[900, 180], [2000, 300], [3000, 410], [4400, 469], [5500, 455], [6800, 413], [7500, 360], [8400, 280]]
  idle_rpm: 900
  redline_rpm: 8000
  inertia_kgm2: 0.18
  engine_brake_nm: 55
gearbox:
  ratios: [3.21, 1.93, 1.30, 1.00, 0.75]
  final_drive: 3.55
  efficiency: 0.88
  shift_time_s: 0.12
  shift_up_rpm: 7600
  shift_down_rpm: 4300
drivetrain: {layout: AWD, tcs: true, front_share: 0.30, lsd_nm_per_rad_s: 120}
brakes: {max_force_n: 26000, front_bias: 0.64, abs: true}
steering: {lock_deg: 22}
aero: {cda_m2: 0.60, cla_m2: 0.25, front_balance: 0.45}
wheels: {radius_front_m: 0.330, radius_rear_m: 0.330, inertia_kgm2: 1.3}
suspension: {roll_front_share: 0.58, load_lag_s: 0.07}
estimates: [mass_kg, weight_front, cg_height_m, track_front_m, track_rear_m, yaw_inertia_kgm2, engine.torque_curve (between published points),
            engine.redline_rpm, gearbox, drivetrain, brakes, steering.lock_deg, aero, wheels, suspension, body]
