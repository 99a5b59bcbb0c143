# Tyre compounds. The model is a combined-slip Magic Formula on the normalised slip
#   rho = sqrt((kappa / peak_slip_ratio)^2 + (tan(alpha) / tan(peak_slip_angle))^2)
#   F = mu(Fz) * Fz * sin(C * atan(B*rho - E*(B*rho - atan(B*rho))))
# with B chosen so the force peaks at rho = 1, and the force pointing along the normalised
# slip vector (longitudinal part kappa/peak_slip_ratio, lateral part tan(alpha)/tan(peak)).
# Load sensitivity: mu(Fz) = mu * (1 - load_sensitivity * (Fz - nominal_load) / nominal_load),
# floored at 0.5 * mu. rolling_resistance is the rolling resistance coefficient on asphalt.
# Peak friction is the paper's GT7 classes' rough equivalent (see ../shared/reference/FACTS.md);
# the values are estimates, calibrated within those ranges against the paper's lap times.
racing_soft:
  full_name: Racing Soft (RS)
  mu: 1.62
  C: 1.50
  E: 0.30
  peak_slip_ratio: 0.10
  peak_slip_angle_deg: 6.0
  load_sensitivity: 0.10
  nominal_load: 3000.0
  rolling_resistance: 0.012
  estimate: true
racing_medium:
  full_name: Racing Medium (RM)
  mu: 1.55
  C: 1.50
  E: 0.30
  peak_slip_ratio: 0.10
  peak_slip_angle_deg: 6.0
  load_sensitivity: 0.10
  nominal_load: 3000.0
  rolling_resistance: 0.012
  estimate: true
sport_soft:
  full_name: Sport Soft (SS)
  # calibrated to GT7 (the Tokyo scenario's lap time) and kept above sport medium, GT7's order:
  # see docs/cars.md, 'Real car or GT7'
  mu: 1.50
  C: 1.45
  E: 0.40
  peak_slip_ratio: 0.12
  peak_slip_angle_deg: 7.5
  load_sensitivity: 0.08
  nominal_load: 3000.0
  rolling_resistance: 0.013
  estimate: true
sport_medium:
  full_name: Sport Medium (SM)
  # calibrated to GT7 (the Spa scenario's lap time), not to the real car's road tyres (1.15-1.2):
  # see docs/cars.md, 'Real car or GT7'
  mu: 1.45
  C: 1.45
  E: 0.40
  peak_slip_ratio: 0.12
  peak_slip_angle_deg: 8.0
  load_sensitivity: 0.08
  nominal_load: 3000.0
  rolling_resistance: 0.013
  estimate: true
comfort_medium:
  full_name: Comfort Medium (CM)
  mu: 1.00
  C: 1.40
  E: 0.45
  peak_slip_ratio: 0.14
  peak_slip_angle_deg: 9.0
  load_sensitivity: 0.08
  nominal_load: 3000.0
  rolling_resistance: 0.014
  estimate: true
