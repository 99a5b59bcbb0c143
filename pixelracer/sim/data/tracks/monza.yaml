# Autodromo Nazionale Monza, current Grand Prix layout (official length 5.793 km), clockwise.
#
# The layout below was fitted to the public racetrack-database centre line (OpenStreetMap-derived,
# 5,790 m) with tools/fit_track_layout.py: straights, arcs and clothoid transitions whose lengths
# and radii a least-squares fit chose; the reference points themselves are not part of this file.
# Everything after the layout (widths, elevation, curbs, run-off, walls, scenery) is hand-authored,
# from public maps and facts; figures marked "est." are estimates. Arc lengths s are in metres from
# the start/finish line along the centre line; n (lateral) is + to the left of the driving direction.
name: monza
full_name: Autodromo Nazionale Monza
source: >-
  Layout fitted to the racetrack-database Monza centre line (LGPL-3.0, from OpenStreetMap);
  elevation 140.4-153.2 m (public figure), profile est.; widths, curbs, run-off and walls est.

# >>> fitted layout (tools/fit_track_layout.py) >>>
start: {x: -0.32, y: 1.09, heading_deg: 84.39}
layout:
  # --- Rettifilo Tribune (main straight) ---
  - {straight: 922.9, name: "Rettifilo Tribune (main straight)"}
  - clothoid: 3.7
  # --- Variante del Rettifilo (T1) ---
  - {arc: {radius: 10.8, angle: -77.08}, name: "Variante del Rettifilo (T1)"}
  - clothoid: 3
  # --- Variante del Rettifilo (T2) ---
  - {arc: {radius: 117.5, angle: -2.89}, name: "Variante del Rettifilo (T2)"}
  - clothoid: 2.2
  - {arc: {radius: 16.4, angle: 102.71}, name: "Variante del Rettifilo (T2)"}
  - clothoid: 9.7
  # --- Curva Biassono / Curva Grande (T3) ---
  - {arc: {radius: 1451.5, angle: -2.36}, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 14.5
  - {arc: {radius: 302.1, angle: -17.75}, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 12.8
  - {straight: 101, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 14.5
  - {arc: {radius: 283.9, angle: -33.64}, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 13.9
  - {arc: {radius: 335.8, angle: -27.63}, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 11.7
  - {arc: {radius: 558, angle: -14.14}, name: "Curva Biassono / Curva Grande (T3)"}
  - clothoid: 14.5
  # --- approach to the Roggia ---
  - {straight: 332.2, name: "approach to the Roggia"}
  - clothoid: 3.1
  # --- Variante della Roggia (T4) ---
  - {arc: {radius: 84.8, angle: 3.78}, name: "Variante della Roggia (T4)"}
  - clothoid: 2.2
  - {arc: {radius: 17.8, angle: 50.26}, name: "Variante della Roggia (T4)"}
  - clothoid: 5.2
  - {arc: {radius: 209.3, angle: 4}, name: "Variante della Roggia (T4)"}
  - clothoid: 5.3
  # --- Variante della Roggia (T5) ---
  - {arc: {radius: 17.5, angle: -53.57}, name: "Variante della Roggia (T5)"}
  - clothoid: 5.2
  # --- Curva di Lesmo approach ---
  - {arc: {radius: 332.8, angle: 10.58}, name: "Curva di Lesmo approach"}
  - clothoid: 12.7
  - {straight: 210.2, name: "Curva di Lesmo approach"}
  - clothoid: 13.8
  # --- Prima Curva di Lesmo (T6) ---
  - {arc: {radius: 74.4, angle: -77.12}, name: "Prima Curva di Lesmo (T6)"}
  - clothoid: 5
  - {arc: {radius: 66.8, angle: -13.68}, name: "Prima Curva di Lesmo (T6)"}
  - clothoid: 6.3
  # --- between the Lesmos ---
  - {straight: 227.4, name: "between the Lesmos"}
  - clothoid: 11.1
  # --- Seconda Curva di Lesmo (T7) ---
  - {arc: {radius: 38.1, angle: -49.34}, name: "Seconda Curva di Lesmo (T7)"}
  - clothoid: 11.3
  # --- Curva del Serraglio (under the old banking) ---
  - {straight: 308.1, name: "Curva del Serraglio (under the old banking)"}
  - clothoid: 12.6
  - {arc: {radius: 614.2, angle: 10.8}, name: "Curva del Serraglio (under the old banking)"}
  - clothoid: 12.4
  - {straight: 576.4, name: "Curva del Serraglio (under the old banking)"}
  - clothoid: 8.4
  # --- Variante Ascari (T8) ---
  - {arc: {radius: 27.5, angle: 34.57}, name: "Variante Ascari (T8)"}
  - clothoid: 9.6
  # --- Variante Ascari (T9) ---
  - {arc: {radius: 2128.6, angle: -0.74}, name: "Variante Ascari (T9)"}
  - clothoid: 10.6
  - {arc: {radius: 116.3, angle: -56.28}, name: "Variante Ascari (T9)"}
  - clothoid: 12.4
  # --- Variante Ascari (T10) ---
  - {arc: {radius: 36.5, angle: 28.45}, name: "Variante Ascari (T10)"}
  - clothoid: 18
  # --- Rettifilo Centro (back straight) ---
  - {straight: 939, name: "Rettifilo Centro (back straight)"}
  - clothoid: 11.5
  # --- Curva Alboreto / Parabolica (T11) ---
  - {arc: {radius: 81.3, angle: -92.26}, name: "Curva Alboreto / Parabolica (T11)"}
  - clothoid: 17.1
  - {arc: {radius: 158.9, angle: -31.82}, name: "Curva Alboreto / Parabolica (T11)"}
  - clothoid: 15.9
  - {arc: {radius: 232.8, angle: -19.7}, name: "Curva Alboreto / Parabolica (T11)"}
  - clothoid: 16.6
  - {arc: {radius: 449.3, angle: -7.69}, name: "Curva Alboreto / Parabolica (T11)"}
  - clothoid: 14.5
  # --- Rettifilo Tribune (main straight) ---
  - {straight: 119.2, name: "Rettifilo Tribune (main straight)"}
  - clothoid: 16.6
  - {arc: {radius: 1008.5, angle: -5.33}, name: "Rettifilo Tribune (main straight)"}
  - clothoid: 15.3
# <<< fitted layout <<<

# Track width: distance from the centre line to the left/right limit, [s, left, right] (m),
# linear between points, periodic. About 12 m on the main straight, 10-11 m elsewhere (est.).
width:
  - [0,    6.0, 6.0]
  - [850,  6.0, 6.0]
  - [920,  5.6, 5.6]    # Rettifilo chicane
  - [1000, 5.4, 5.4]
  - [1800, 5.3, 5.3]    # end of the Curva Grande
  - [2120, 5.2, 5.2]    # Roggia
  - [2480, 5.0, 5.0]    # Lesmo 1
  - [2900, 5.0, 5.0]    # Lesmo 2
  - [3900, 5.2, 5.2]    # Ascari
  - [4200, 5.1, 5.1]
  - [5100, 5.2, 5.2]    # Parabolica entry
  - [5550, 5.8, 5.8]
  - [5700, 6.0, 6.0]

# Elevation (m above sea level), periodic cubic spline through [s, z]. Monza is practically flat:
# 140.4-153.2 m. Highest around the Lesmos at the park's northern end, lowest on the back straight
# towards the Parabolica (profile est.).
elevation:
  - [0,    144.0]
  - [900,  146.8]   # Rettifilo
  - [1500, 149.6]   # Curva Grande
  - [2150, 151.6]   # Roggia
  - [2550, 153.0]   # Lesmo 1 (highest)
  - [2880, 152.6]   # Lesmo 2
  - [3320, 149.5]   # under the old banking
  - [3950, 145.4]   # Ascari
  - [4650, 141.6]
  - [5150, 140.5]   # Parabolica entry (lowest)
  - [5550, 141.5]

# Curbs: [from, to) in s, side (left/right/both), width (m) beyond the track limit.
# Apex curbs on the inside, exit curbs on the outside.
curbs:
  - {from: 922,  to: 946,  side: right, width: 1.5}   # Rettifilo T1 apex
  - {from: 950,  to: 984,  side: left,  width: 1.5}   # Rettifilo T2 apex
  - {from: 976,  to: 1005, side: right, width: 1.5}   # Rettifilo exit
  - {from: 1290, to: 1460, side: right, width: 1.0}   # Curva Grande apex
  - {from: 1640, to: 1790, side: left,  width: 1.0}   # Curva Grande exit
  - {from: 2132, to: 2158, side: left,  width: 1.5}   # Roggia T4 apex
  - {from: 2175, to: 2196, side: right, width: 1.5}   # Roggia T5 apex
  - {from: 2190, to: 2220, side: left,  width: 1.5}   # Roggia exit
  - {from: 2515, to: 2605, side: right, width: 1.2}   # Lesmo 1 apex
  - {from: 2595, to: 2645, side: left,  width: 1.2}   # Lesmo 1 exit
  - {from: 2862, to: 2898, side: right, width: 1.2}   # Lesmo 2 apex
  - {from: 2890, to: 2930, side: left,  width: 1.5}   # Lesmo 2 exit
  - {from: 3938, to: 3962, side: left,  width: 1.5}   # Ascari T8 apex
  - {from: 4010, to: 4115, side: right, width: 1.2}   # Ascari T9 apex
  - {from: 4128, to: 4153, side: left,  width: 1.5}   # Ascari T10 apex
  - {from: 4145, to: 4190, side: right, width: 1.5}   # Ascari exit
  - {from: 5125, to: 5260, side: right, width: 1.2}   # Parabolica apex
  - {from: 5420, to: 5560, side: left,  width: 1.2}   # Parabolica exit

# Run-off beyond the limits (and curbs): surface and width (m); the barrier stands at its end.
# Grass by default; gravel traps at the chicanes, the Curva Grande, Lesmo 2, Ascari and the
# Parabolica; asphalt run-off at Lesmo 1 and the Parabolica exit (est.).
runoff:
  surface: grass
  width: 14.0
  sections:
    - {from: 5650, to: 860,  side: left,  surface: grass,          width: 10.0}  # main straight, grandstand side
    - {from: 860,  to: 1010, side: left,  surface: gravel,         width: 40.0}  # Rettifilo, straight on
    - {from: 880,  to: 1010, side: right, surface: gravel,         width: 15.0}
    - {from: 1010, to: 1800, side: left,  surface: gravel,         width: 25.0}  # Curva Grande outside
    - {from: 2080, to: 2180, side: right, surface: gravel,         width: 30.0}  # Roggia, straight on
    - {from: 2160, to: 2230, side: left,  surface: gravel,         width: 18.0}
    - {from: 2470, to: 2660, side: left,  surface: asphalt_runoff, width: 20.0}  # Lesmo 1 outside
    - {from: 2840, to: 2940, side: left,  surface: gravel,         width: 20.0}  # Lesmo 2 outside
    - {from: 3200, to: 3400, side: both,  surface: grass,          width: 8.0}   # Serraglio, under the old banking
    - {from: 3890, to: 3990, side: right, surface: gravel,         width: 30.0}  # Ascari T8, straight on
    - {from: 3990, to: 4130, side: left,  surface: gravel,         width: 25.0}  # Ascari T9 outside
    - {from: 4130, to: 4210, side: right, surface: gravel,         width: 20.0}  # Ascari exit
    - {from: 5080, to: 5420, side: left,  surface: gravel,         width: 30.0}  # Parabolica outside
    - {from: 5420, to: 5650, side: left,  surface: asphalt_runoff, width: 20.0}  # Parabolica exit

# Barriers that do not stand at the end of the run-off: offset (m) beyond the track limit.
walls:
  - {from: 5600, to: 450,  side: right, offset: 3.0}   # pit wall
  - {from: 3290, to: 3360, side: both,  offset: 6.0}   # abutments of the old banking's bridge

# Sector 2 starts after the Curva Grande, sector 3 after the Ascari (est.).
sectors: [1950, 4200]

# For renderers (kept in Track.meta). Distances in m beyond the track limit.
scenery:
  trees:                                   # the Parco di Monza's woods line nearly the whole lap
    - {from: 300,  to: 880,  side: both,  distance: 25}
    - {from: 1010, to: 2100, side: both,  distance: 30}
    - {from: 2100, to: 3900, side: both,  distance: 22}
    - {from: 4200, to: 5080, side: both,  distance: 25}
    - {from: 5080, to: 5500, side: right, distance: 30}
  grandstands:
    - {from: 5700, to: 350,  side: left}    # main grandstand opposite the pits
    - {from: 5750, to: 250,  side: right}   # above the pit garages
    - {from: 860,  to: 990,  side: left}    # Rettifilo
    - {from: 2120, to: 2200, side: right}   # Roggia
    - {from: 3930, to: 4060, side: right}   # Ascari
    - {from: 5150, to: 5520, side: left}    # Parabolica
  buildings:
    - {from: 5750, to: 300,  side: right, height: 12}   # pit building and paddock
  bridges:
    - {s: 480}                              # footbridge over the main straight
    - {s: 1850}                             # the old high-speed oval's banking overhead
    - {s: 3325}                             # Serraglio: under the old banking again
    - {s: 4700}                             # footbridge on the back straight
  gantry: {s: 0}
  landmarks:
    - {s: 150, side: left, kind: podium}
    - {s: 3325, side: left, kind: old_banking, note: "Pista di Alta Velocita, the 1955 banked oval"}

corners:
  - {name: Variante del Rettifilo, s: 926}
  - {name: Curva Biassono (Curva Grande), s: 991}
  - {name: Variante della Roggia, s: 2129}
  - {name: Prima Curva di Lesmo, s: 2497}
  - {name: Seconda Curva di Lesmo, s: 2863}
  - {name: Curva del Serraglio, s: 3228}
  - {name: Variante Ascari, s: 3941}
  - {name: Curva Alboreto (Parabolica), s: 5119}
