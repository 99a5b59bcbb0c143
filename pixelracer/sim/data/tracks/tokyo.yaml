# Tokyo Expressway, central loop, clockwise: a fictional elevated urban expressway loop in the
# spirit of GT7's "Tokyo Expressway - Central Clockwise" (itself built on parts of the real Shuto
# C1 ring). No public geometry exists, so this is our own design: 4.21 km, 13 medium- and
# high-speed corners (radii 104-372 m, no hairpin), concrete walls on both sides for the whole
# lap with essentially no run-off, a narrow 8.4-9.2 m carriageway, gentle undulation and a tunnel
# under a junction. Designed with tools/point_mass_lap.py so that a NISMO 400R-like car
# (1,550 kg, ~290 kW at the wheels, sport-soft tyres mu ~1.25, CdA 0.7) laps in 78-80 s in that estimate (racing line);
# then every length and s position was scaled by 0.955 so that the full vehicle model's reference
# lap (`pixelracer reference --scenario tokyo`, 83.3 s) lands within 4 % of GT7's fastest human (80.8 s).
# s: metres from the start/finish line along the centre line; n: + to the left.
name: tokyo
full_name: Tokyo Expressway - Central Clockwise (pixelracer design)
source: >-
  Fictional design (pixelracer). Corner radii and lengths chosen for a GT7-like lap of about
  80 s in the point-mass estimate; elevation, widths and scenery are plausible inventions.
start: {x: 0.0, y: 0.0, heading_deg: 0.0}
layout:
  - {straight: 291.7, name: "main straight (start/finish)"}
  - clothoid: 23.9
  - {arc: {radius: 186.2, angle: -55}, name: "T1"}
  - clothoid: 23.9
  - {straight: 167.3}
  - clothoid: 23.9
  - {arc: {radius: 335.2, angle: 20}, name: "T2"}
  - clothoid: 23.9
  - {straight: 161.0}
  - clothoid: 23.9
  - {arc: {radius: 119.2, angle: -60}, name: "T3"}
  - clothoid: 23.9
  - {straight: 151.2, name: "tunnel straight"}
  - clothoid: 23.9
  - {arc: {radius: 298.0, angle: -30}, name: "T4"}
  - clothoid: 23.9
  - {straight: 67.3}
  - clothoid: 23.9
  - {arc: {radius: 223.5, angle: 25}, name: "T5"}
  - clothoid: 23.9
  - {straight: 214.9, name: "long straight"}
  - clothoid: 23.9
  - {arc: {radius: 104.3, angle: -65}, name: "T6"}
  - clothoid: 23.9
  - {straight: 113.7}
  - clothoid: 23.9
  - {arc: {radius: 372.4, angle: -20}, name: "T7"}
  - clothoid: 23.9
  - {straight: 68.1}
  - clothoid: 23.9
  - {arc: {radius: 186.2, angle: 35}, name: "T8"}
  - clothoid: 23.9
  - {arc: {radius: 149.0, angle: -60}, name: "T9"}
  - clothoid: 23.9
  - {straight: 197.2, name: "back straight"}
  - clothoid: 23.9
  - {arc: {radius: 260.7, angle: -45}, name: "T10"}
  - clothoid: 23.9
  - {straight: 149.2}
  - clothoid: 23.9
  - {arc: {radius: 372.4, angle: 20}, name: "T11"}
  - clothoid: 23.9
  - {straight: 127.4}
  - clothoid: 23.9
  - {arc: {radius: 134.1, angle: -55}, name: "T12"}
  - clothoid: 23.9
  - {straight: 165.6}
  - clothoid: 23.9
  - {arc: {radius: 223.5, angle: -20.26}, name: "T13"}
  - clothoid: 23.9

# Carriageway: about 8.8 m between the limits (two narrow lanes and shoulders), 8.4 m in the tunnel.
width:
  - [0.0,    4.4, 4.4]
  - [286.5,  4.6, 4.6]    # a little wider through T1 (merging lane)
  - [668.5,  4.4, 4.4]
  - [1079.1, 4.2, 4.2]    # tunnel
  - [1585.3, 4.2, 4.2]
  - [1680.8, 4.4, 4.4]
  - [2387.5, 4.4, 4.4]
  - [2483.0, 4.6, 4.6]    # T8-T9 S-bend, wider
  - [2769.5, 4.4, 4.4]

# Elevation (m above sea level): the viaduct at 23-33 m, dropping into the tunnel at 15-16 m,
# grades within 4 % (est.).
elevation:
  - [0.0,    25.0]
  - [382.0,  27.0]
  - [764.0,  30.5]
  - [955.0, 27.0]
  - [1165.1, 20.0]
  - [1375.2, 15.5]   # lowest, in the tunnel
  - [1604.4, 18.5]
  - [1814.5, 25.5]
  - [2101.0, 29.5]
  - [2387.5, 33.0]   # highest, over the junction
  - [2674.0, 30.5]
  - [2960.5, 26.5]
  - [3247.0, 23.5]
  - [3533.5, 27.0]
  - [3867.8, 24.0]

# No raised curbs: the edges are painted lines.
curbs: []

# No run-off to speak of: a strip of asphalt shoulder, then the concrete wall (at the end of
# the run-off, on both sides, everywhere).
runoff:
  surface: asphalt_runoff
  width: 0.6
  sections:
    - {from: 1079.1, to: 1604.4, side: both, surface: asphalt_runoff, width: 0.4}   # tunnel

sectors: [1432, 2827]

# Renderer extras (Track.meta): the tunnel, and the city around the viaduct.
tunnels:
  - {from: 1098.2, to: 1585.3}
scenery:
  trees: []
  grandstands: []
  buildings:
    - {from: 0.0,    to: 1079.1, side: left,  height: 45}
    - {from: 0.0,    to: 1079.1, side: right, height: 30}
    - {from: 1604.4, to: 2387.5, side: left,  height: 60}
    - {from: 1604.4, to: 2387.5, side: right, height: 35}
    - {from: 2387.5, to: 3247.0, side: left,  height: 25}
    - {from: 2387.5, to: 3247.0, side: right, height: 80}   # office towers outside the S-bend
    - {from: 3247.0, to: 4205.8, side: left,  height: 40}
    - {from: 3247.0, to: 4205.8, side: right, height: 50}
  bridges:                       # overpasses and sign gantries spanning the carriageway
    - {s: 439.3}
    - {s: 916.8}
    - {s: 2244.2}
    - {s: 3103.8}
    - {s: 3772.2}
  gantry: {s: 0.0}
  lamps: {spacing: 45, side: both}
  landmarks:
    - {s: 2101.0, side: right, kind: tower, note: "a red lattice TV tower in the distance"}
    - {s: 2865.0, side: left, kind: river, note: "the expressway runs over a canal"}

corners:
  - {name: T1, s: 315.1}
  - {name: T2, s: 709.6}
  - {name: T3, s: 1035.2}
  - {name: T4 (tunnel), s: 1359.0}
  - {name: T5, s: 1630.2}
  - {name: T6, s: 1990.2}
  - {name: T7, s: 2270.0}
  - {name: T8, s: 2515.5}
  - {name: T9, s: 2653.0}
  - {name: T10, s: 3054.1}
  - {name: T11, s: 3456.1}
  - {name: T12, s: 3760.8}
  - {name: T13, s: 4103.6}
