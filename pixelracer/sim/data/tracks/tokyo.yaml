# Tokyo Expressway, central loop, clockwise: a fictional elevated urban expressway loop in the
# spirit of GT7's "Tokyo Expressway - Central Clockwise" (itself built on parts of the real Shuto
# C1 ring). No public geometry exists, so this is our own design: 4.40 km, 13 medium- and
# high-speed corners (radii 109-390 m, no hairpin), concrete walls on both sides for the whole
# lap with essentially no run-off, a narrow 8.4-9.2 m carriageway, gentle undulation and a tunnel
# under a junction. Designed with tools/point_mass_lap.py so that a NISMO 400R-like car
# (1,550 kg, ~290 kW at the wheels, sport-soft tyres mu ~1.25, CdA 0.7) laps in 78-80 s in that estimate (racing line).
# s: metres from the start/finish line along the centre line; n: + to the left.
name: tokyo
full_name: Tokyo Expressway - Central Clockwise (pixelracer design)
source: >-
  Fictional design (pixelracer). Corner radii and lengths chosen for a GT7-like lap of about
  80 s in the point-mass estimate; elevation, widths and scenery are plausible inventions.
start: {x: 0.0, y: 0.0, heading_deg: 0.0}
layout:
  - {straight: 305.4, name: "main straight (start/finish)"}
  - clothoid: 25.0
  - {arc: {radius: 195.0, angle: -55}, name: "T1"}
  - clothoid: 25.0
  - {straight: 175.2}
  - clothoid: 25.0
  - {arc: {radius: 351.0, angle: 20}, name: "T2"}
  - clothoid: 25.0
  - {straight: 168.6}
  - clothoid: 25.0
  - {arc: {radius: 124.8, angle: -60}, name: "T3"}
  - clothoid: 25.0
  - {straight: 158.3, name: "tunnel straight"}
  - clothoid: 25.0
  - {arc: {radius: 312.0, angle: -30}, name: "T4"}
  - clothoid: 25.0
  - {straight: 70.5}
  - clothoid: 25.0
  - {arc: {radius: 234.0, angle: 25}, name: "T5"}
  - clothoid: 25.0
  - {straight: 225.0, name: "long straight"}
  - clothoid: 25.0
  - {arc: {radius: 109.2, angle: -65}, name: "T6"}
  - clothoid: 25.0
  - {straight: 119.1}
  - clothoid: 25.0
  - {arc: {radius: 390.0, angle: -20}, name: "T7"}
  - clothoid: 25.0
  - {straight: 71.3}
  - clothoid: 25.0
  - {arc: {radius: 195.0, angle: 35}, name: "T8"}
  - clothoid: 25.0
  - {arc: {radius: 156.0, angle: -60}, name: "T9"}
  - clothoid: 25.0
  - {straight: 206.5, name: "back straight"}
  - clothoid: 25.0
  - {arc: {radius: 273.0, angle: -45}, name: "T10"}
  - clothoid: 25.0
  - {straight: 156.2}
  - clothoid: 25.0
  - {arc: {radius: 390.0, angle: 20}, name: "T11"}
  - clothoid: 25.0
  - {straight: 133.4}
  - clothoid: 25.0
  - {arc: {radius: 140.4, angle: -55}, name: "T12"}
  - clothoid: 25.0
  - {straight: 173.4}
  - clothoid: 25.0
  - {arc: {radius: 234.0, angle: -20.26}, name: "T13"}
  - clothoid: 25.0

# Carriageway: about 8.8 m between the limits (two narrow lanes and shoulders), 8.4 m in the tunnel.
width:
  - [0,    4.4, 4.4]
  - [300,  4.6, 4.6]    # a little wider through T1 (merging lane)
  - [700,  4.4, 4.4]
  - [1130, 4.2, 4.2]    # tunnel
  - [1660, 4.2, 4.2]
  - [1760, 4.4, 4.4]
  - [2500, 4.4, 4.4]
  - [2600, 4.6, 4.6]    # T8-T9 S-bend, wider
  - [2900, 4.4, 4.4]

# Elevation (m above sea level): the viaduct at 23-33 m, dropping into the tunnel at 15-16 m,
# grades within 4 % (est.).
elevation:
  - [0,    25.0]
  - [400,  27.0]
  - [800,  30.5]
  - [1000, 27.0]
  - [1220, 20.0]
  - [1440, 15.5]   # lowest, in the tunnel
  - [1680, 18.5]
  - [1900, 25.5]
  - [2200, 29.5]
  - [2500, 33.0]   # highest, over the junction
  - [2800, 30.5]
  - [3100, 26.5]
  - [3400, 23.5]
  - [3700, 27.0]
  - [4050, 24.0]

# No raised curbs: the edges are painted lines.
curbs: []

# No run-off to speak of: a strip of asphalt shoulder, then the concrete wall (at the end of
# the run-off, on both sides, everywhere).
runoff:
  surface: asphalt_runoff
  width: 0.6
  sections:
    - {from: 1130, to: 1680, side: both, surface: asphalt_runoff, width: 0.4}   # tunnel

sectors: [1500, 2960]

# Renderer extras (Track.meta): the tunnel, and the city around the viaduct.
tunnels:
  - {from: 1150, to: 1660}
scenery:
  trees: []
  grandstands: []
  buildings:
    - {from: 0,    to: 1130, side: left,  height: 45}
    - {from: 0,    to: 1130, side: right, height: 30}
    - {from: 1680, to: 2500, side: left,  height: 60}
    - {from: 1680, to: 2500, side: right, height: 35}
    - {from: 2500, to: 3400, side: left,  height: 25}
    - {from: 2500, to: 3400, side: right, height: 80}   # office towers outside the S-bend
    - {from: 3400, to: 4404, side: left,  height: 40}
    - {from: 3400, to: 4404, side: right, height: 50}
  bridges:                       # overpasses and sign gantries spanning the carriageway
    - {s: 460}
    - {s: 960}
    - {s: 2350}
    - {s: 3250}
    - {s: 3950}
  gantry: {s: 0}
  lamps: {spacing: 45, side: both}
  landmarks:
    - {s: 2200, side: right, kind: tower, note: "a red lattice TV tower in the distance"}
    - {s: 3000, side: left, kind: river, note: "the expressway runs over a canal"}

corners:
  - {name: T1, s: 330}
  - {name: T2, s: 743}
  - {name: T3, s: 1084}
  - {name: T4 (tunnel), s: 1423}
  - {name: T5, s: 1707}
  - {name: T6, s: 2084}
  - {name: T7, s: 2377}
  - {name: T8, s: 2634}
  - {name: T9, s: 2778}
  - {name: T10, s: 3198}
  - {name: T11, s: 3619}
  - {name: T12, s: 3938}
  - {name: T13, s: 4297}
