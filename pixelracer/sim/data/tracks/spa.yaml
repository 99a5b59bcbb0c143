# Circuit de Spa-Francorchamps (official length 7.004 km), clockwise.
#
# The layout below was fitted to the public racetrack-database centre line (OpenStreetMap-derived,
# 7,000 m) with tools/fit_track_layout.py; only the fitted piece parameters are kept here. The rest
# (widths, elevation, curbs, run-off, walls, scenery) is hand-authored from public facts; "est."
# marks estimates. s: metres from the start/finish line along the centre line; n: + to the left.
name: spa
full_name: Circuit de Spa-Francorchamps
source: >-
  Layout fitted to the racetrack-database Spa centre line (LGPL-3.0, from OpenStreetMap).
  Elevation: lowest 365.6 m at Stavelot, highest 467.8 m at the exit of Les Combes (public
  figures); line about 413 m, the rest of the profile est. Widths, curbs, run-off, walls est.

# >>> fitted layout (tools/fit_track_layout.py) >>>
start: {x: -0.22, y: 2.08, heading_deg: 122.204}
layout:
  # --- start/finish straight ---
  - {straight: 362.4, name: "start/finish straight"}
  - clothoid: 9.3
  # --- La Source (T1) ---
  - {arc: {radius: 23.2, angle: -69.45}, name: "La Source (T1)"}
  - clothoid: 1.1
  - {arc: {radius: 10.1, angle: -44.2}}
  - clothoid: 5.2
  # --- descent to Eau Rouge ---
  - {arc: {radius: 2908, angle: -2.12}, name: "descent to Eau Rouge"}
  - clothoid: 14.9
  - {arc: {radius: 629.9, angle: -21.8}}
  - clothoid: 12
  - {straight: 241.8}
  - clothoid: 15.4
  # --- Eau Rouge (T2) ---
  - {arc: {radius: 103.6, angle: 15.97}, name: "Eau Rouge (T2)"}
  - clothoid: 13.8
  # --- Raidillon (T3) ---
  - {arc: {radius: 151.5, angle: -54.57}, name: "Raidillon (T3)"}
  - clothoid: 21.6
  # --- Raidillon crest (T4) ---
  - {arc: {radius: 141.5, angle: 22.42}, name: "Raidillon crest (T4)"}
  - clothoid: 13.3
  # --- Kemmel straight ---
  - {straight: 226.7, name: "Kemmel straight"}
  - clothoid: 13.4
  - {arc: {radius: 328.4, angle: -14.2}}
  - clothoid: 13.4
  - {straight: 730}
  - clothoid: 14.7
  # --- Les Combes (T5) ---
  - {arc: {radius: 47.9, angle: -66.38}, name: "Les Combes (T5)"}
  - clothoid: 12.8
  # --- Les Combes (T6) ---
  - {arc: {radius: 52.2, angle: 67.98}, name: "Les Combes (T6)"}
  - clothoid: 11.2
  # --- Les Combes (T7) ---
  - {arc: {radius: 4248.4, angle: -1.01}, name: "Les Combes (T7)"}
  - clothoid: 14.8
  - {arc: {radius: 56.2, angle: -55.1}}
  - clothoid: 11.1
  # --- run down to Bruxelles ---
  - {straight: 285.2, name: "run down to Bruxelles"}
  - clothoid: 8.7
  # --- Bruxelles (T8) ---
  - {arc: {radius: 40.6, angle: -19.49}, name: "Bruxelles (T8)"}
  - clothoid: 5.8
  - {arc: {radius: 51, angle: -143.8}}
  - clothoid: 15.1
  # --- Speaker's Corner (T9) ---
  - {arc: {radius: 2642.2, angle: 2.2}, name: "Speaker's Corner (T9)"}
  - clothoid: 12.9
  - {arc: {radius: 52.8, angle: 64.02}}
  - clothoid: 17
  # --- run down to Pouhon ---
  - {arc: {radius: 1003.7, angle: -10.86}, name: "run down to Pouhon"}
  - clothoid: 13
  - {straight: 221.9}
  - clothoid: 14.4
  # --- Pouhon (T10) ---
  - {arc: {radius: 97.1, angle: 66.52}, name: "Pouhon (T10)"}
  - clothoid: 9.8
  - {arc: {radius: 1204.7, angle: 1.92}}
  - clothoid: 12.9
  # --- Pouhon (T11) ---
  - {arc: {radius: 151, angle: 66.25}, name: "Pouhon (T11)"}
  - clothoid: 13.9
  # --- run to Les Fagnes ---
  - {straight: 297.5, name: "run to Les Fagnes"}
  - clothoid: 15.5
  # --- Les Fagnes (T12) ---
  - {arc: {radius: 70.4, angle: -73.38}, name: "Les Fagnes (T12)"}
  - clothoid: 10
  - {arc: {radius: 128.8, angle: -15.43}}
  - clothoid: 12.7
  # --- Les Fagnes (T13) ---
  - {arc: {radius: 73.7, angle: 84.13}, name: "Les Fagnes (T13)"}
  - clothoid: 12
  # --- run to Campus ---
  - {straight: 178, name: "run to Campus"}
  - clothoid: 13.7
  # --- Campus (T14) ---
  - {arc: {radius: 48.8, angle: -78.14}, name: "Campus (T14)"}
  - clothoid: 11.1
  # --- Stavelot approach ---
  - {straight: 103.5, name: "Stavelot approach"}
  - clothoid: 12.3
  # --- Stavelot (T15) ---
  - {arc: {radius: 99.6, angle: -66.54}, name: "Stavelot (T15)"}
  - clothoid: 11.2
  # --- Paul Frere (T16) ---
  - {arc: {radius: 537.6, angle: -29.6}, name: "Paul Frere (T16)"}
  - clothoid: 9.4
  # --- Paul Frere (T16), exit kink ---
  - {arc: {radius: 521.7, angle: -12.05}, name: "Paul Frere (T16), exit kink"}
  - clothoid: 12.7
  # --- run to Blanchimont ---
  - {straight: 144.8, name: "run to Blanchimont"}
  - clothoid: 11.3
  # --- Blanchimont (T17) ---
  - {arc: {radius: 290.2, angle: 35.4}, name: "Blanchimont (T17)"}
  - clothoid: 15.5
  - {straight: 128.4}
  - clothoid: 13
  - {arc: {radius: 136.8, angle: 39.02}}
  - clothoid: 15.5
  # --- approach to the Bus Stop ---
  - {straight: 180.7, name: "approach to the Bus Stop"}
  - clothoid: 12.3
  - {arc: {radius: 456, angle: -13.83}}
  - clothoid: 17.5
  - {straight: 151}
  - clothoid: 16.5
  # --- Bus Stop chicane (T18) ---
  - {arc: {radius: 14.1, angle: -56.44}, name: "Bus Stop chicane (T18)"}
  - clothoid: 1.9
  - {arc: {radius: 88.5, angle: -14.72}}
  - clothoid: 5.1
  # --- Bus Stop chicane (T19) ---
  - {arc: {radius: 14.6, angle: 36.55}, name: "Bus Stop chicane (T19)"}
  - clothoid: 0.4
  - {arc: {radius: 19, angle: 79.89}}
  - clothoid: 5.1
  # --- start/finish straight ---
  - {straight: 168.4, name: "start/finish straight"}
  - clothoid: 0.6
# <<< fitted layout <<<

# Track width [s, left, right] (m): a wide start/finish straight, 12-13 m elsewhere (est.).
width:
  - [0,    7.0, 7.0]
  - [340,  7.2, 7.2]    # La Source
  - [460,  6.6, 6.6]
  - [1020, 6.4, 6.4]    # Eau Rouge
  - [1340, 6.3, 6.3]    # Kemmel
  - [2380, 6.3, 6.3]    # Les Combes
  - [2700, 6.0, 6.0]
  - [2990, 6.2, 6.2]    # Bruxelles
  - [3780, 6.4, 6.4]    # Pouhon
  - [4440, 6.0, 6.0]    # Fagnes
  - [4900, 6.2, 6.2]    # Campus, Stavelot
  - [5800, 6.3, 6.3]    # Blanchimont
  - [6720, 6.2, 6.2]    # Bus Stop
  - [6880, 7.0, 7.0]

# Elevation (m above sea level), periodic cubic spline through [s, z] (profile est. between the
# public figures). Down from La Source to Eau Rouge at up to ~10 %, the compression at the bottom,
# the Raidillon climbing ~37 m at up to ~17 %, Kemmel climbing on to the top at the exit of
# Les Combes (467.8 m), the long descent through Bruxelles and Pouhon to Stavelot (365.6 m), and
# ~47 m back up through Blanchimont and the Bus Stop.
elevation:
  - [0,    413.0]
  - [200,  411.8]
  - [390,  410.0]   # La Source
  - [470,  406.5]
  - [620,  393.0]   # -9 to -10 %
  - [800,  379.5]
  - [950,  373.0]
  - [1045, 371.6]   # Eau Rouge, bottom of the compression
  - [1100, 375.2]
  - [1160, 384.5]
  - [1220, 394.5]   # Raidillon, ~17 %
  - [1290, 404.5]
  - [1360, 409.5]   # crest
  - [1800, 428.0]
  - [2300, 452.0]   # Kemmel, climbing ~5 %
  - [2480, 460.0]   # Les Combes
  - [2640, 466.2]
  - [2730, 467.8]   # exit of Les Combes: the highest point
  - [2990, 459.0]
  - [3100, 453.5]   # Bruxelles
  - [3300, 443.0]
  - [3560, 429.0]
  - [3780, 417.0]   # Pouhon entry
  - [3960, 406.0]
  - [4150, 396.0]
  - [4460, 385.0]   # Fagnes
  - [4720, 376.5]
  - [4950, 370.0]   # Campus
  - [5180, 365.6]   # Stavelot: the lowest point
  - [5400, 369.5]
  - [5650, 378.0]
  - [5900, 389.5]   # Blanchimont
  - [6200, 401.5]
  - [6500, 409.0]
  - [6750, 412.3]   # Bus Stop
  - [6900, 413.3]

# Curbs: [from, to) in s, side, width (m) beyond the limit. Apexes inside, exits outside.
curbs:
  - {from: 370,  to: 412,  side: right, width: 1.5}   # La Source apex
  - {from: 402,  to: 445,  side: left,  width: 1.5}   # La Source exit
  - {from: 1045, to: 1076, side: left,  width: 1.2}   # Eau Rouge
  - {from: 1100, to: 1200, side: right, width: 1.2}   # Raidillon apex
  - {from: 1195, to: 1245, side: left,  width: 1.2}   # Raidillon exit
  - {from: 1258, to: 1306, side: left,  width: 1.2}   # Raidillon crest
  - {from: 1300, to: 1335, side: right, width: 1.2}
  - {from: 2405, to: 2458, side: right, width: 1.5}   # Les Combes T5
  - {from: 2472, to: 2532, side: left,  width: 1.5}   # T6
  - {from: 2525, to: 2552, side: right, width: 1.5}
  - {from: 2638, to: 2688, side: right, width: 1.5}   # T7
  - {from: 2682, to: 2712, side: left,  width: 1.5}
  - {from: 3015, to: 3138, side: right, width: 1.5}   # Bruxelles
  - {from: 3132, to: 3168, side: left,  width: 1.5}
  - {from: 3272, to: 3327, side: left,  width: 1.5}   # T9
  - {from: 3320, to: 3352, side: right, width: 1.5}
  - {from: 3820, to: 3895, side: left,  width: 1.2}   # Pouhon, first apex
  - {from: 3990, to: 4132, side: left,  width: 1.2}   # Pouhon, second apex
  - {from: 4120, to: 4165, side: right, width: 1.2}
  - {from: 4468, to: 4592, side: right, width: 1.5}   # Fagnes T12
  - {from: 4615, to: 4716, side: left,  width: 1.5}   # Fagnes T13
  - {from: 4708, to: 4742, side: right, width: 1.5}
  - {from: 4925, to: 4986, side: right, width: 1.5}   # Campus
  - {from: 4980, to: 5008, side: left,  width: 1.5}
  - {from: 5130, to: 5228, side: right, width: 1.5}   # Stavelot
  - {from: 5222, to: 5262, side: left,  width: 1.5}
  - {from: 5850, to: 5960, side: left,  width: 1.0}   # Blanchimont
  - {from: 6150, to: 6235, side: left,  width: 1.0}
  - {from: 6740, to: 6780, side: right, width: 1.5}   # Bus Stop T18
  - {from: 6785, to: 6821, side: left,  width: 1.5}   # Bus Stop T19
  - {from: 6815, to: 6845, side: right, width: 1.5}

# Run-off: mostly asphalt, gravel at the Raidillon's outside, Les Combes, Pouhon, Stavelot and
# Blanchimont; grass with close guard rails along the Kemmel straight and in the woods (est.).
runoff:
  surface: asphalt_runoff
  width: 20.0
  sections:
    - {from: 6860, to: 330,  side: both,  surface: asphalt_runoff, width: 12.0}  # start/finish straight
    - {from: 330,  to: 460,  side: left,  surface: asphalt_runoff, width: 35.0}  # La Source, straight on
    - {from: 480,  to: 1000, side: both,  surface: grass,          width: 10.0}  # descent to Eau Rouge
    - {from: 1100, to: 1300, side: left,  surface: gravel,         width: 25.0}  # Raidillon outside
    - {from: 1340, to: 2360, side: both,  surface: grass,          width: 8.0}   # Kemmel straight
    - {from: 2360, to: 2470, side: left,  surface: gravel,         width: 25.0}  # Les Combes, straight on
    - {from: 2720, to: 2970, side: both,  surface: grass,          width: 10.0}
    - {from: 3370, to: 3760, side: both,  surface: grass,          width: 10.0}
    - {from: 3780, to: 4160, side: right, surface: gravel,         width: 30.0}  # Pouhon outside
    - {from: 4160, to: 4430, side: both,  surface: grass,          width: 10.0}
    - {from: 4740, to: 4900, side: both,  surface: grass,          width: 10.0}
    - {from: 5100, to: 5260, side: left,  surface: gravel,         width: 20.0}  # Stavelot outside
    - {from: 5260, to: 5780, side: both,  surface: grass,          width: 10.0}  # in the woods
    - {from: 5780, to: 6260, side: right, surface: gravel,         width: 25.0}  # Blanchimont outside
    - {from: 6280, to: 6700, side: both,  surface: grass,          width: 10.0}

# Walls beyond the run-off's end: the pit wall on the start/finish straight.
walls:
  - {from: 6880, to: 300, side: right, offset: 3.0}   # pit wall (pits on the right)

# Sector 2 starts before Les Combes, sector 3 after Stavelot (est.).
sectors: [2250, 5300]

scenery:
  trees:                                  # the Ardennes forest
    - {from: 460,  to: 1000, side: both,  distance: 20}
    - {from: 1300, to: 2360, side: both,  distance: 15}
    - {from: 2700, to: 3760, side: both,  distance: 20}
    - {from: 4150, to: 5780, side: both,  distance: 18}
    - {from: 6260, to: 6700, side: both,  distance: 20}
  grandstands:
    - {from: 6880, to: 250,  side: left}    # main grandstand
    - {from: 330,  to: 470,  side: left}    # La Source
    - {from: 960,  to: 1120, side: right}   # Eau Rouge
    - {from: 3800, to: 3950, side: right}   # Pouhon banks
    - {from: 5850, to: 5980, side: right}   # Blanchimont
    - {from: 6690, to: 6850, side: right}   # Bus Stop
  buildings:
    - {from: 6880, to: 300,  side: right, height: 14}   # pit building
  bridges:
    - {s: 560}                              # the footbridge after La Source
    - {s: 1500}                             # Kemmel footbridge over the top of the Raidillon
    - {s: 6950}                             # footbridge at the pit exit
  gantry: {s: 0}
  landmarks:
    - {s: 1040, side: both, kind: stream, note: "the Eau Rouge brook at the bottom of the dip"}

corners:
  - {name: La Source, s: 372}
  - {name: Eau Rouge, s: 1045}
  - {name: Raidillon, s: 1088}
  - {name: Les Combes, s: 2402}
  - {name: Bruxelles, s: 2992}
  - {name: Speaker's Corner, s: 3269}
  - {name: Pouhon, s: 3785}
  - {name: Les Fagnes, s: 4462}
  - {name: Campus, s: 4922}
  - {name: Stavelot, s: 5115}
  - {name: Paul Frere, s: 5242}
  - {name: Blanchimont, s: 5808}
  - {name: Bus Stop, s: 6740}
