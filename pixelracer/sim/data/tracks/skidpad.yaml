# A wide constant-radius circle (radius 60 m at the centre line) for steady-state cornering tests.
# Counter-clockwise, flat, asphalt run-off.
name: skidpad
full_name: Skidpad (R = 60 m)
start: {x: 0.0, y: -60.0, heading_deg: 0.0}
layout:
  - arc: {radius: 60, angle: 360}
width: {left: 12.0, right: 12.0}
runoff: {surface: asphalt_runoff, width: 20.0}
