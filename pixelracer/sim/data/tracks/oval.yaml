# A small oval for tests and quick runs: two 150 m straights joined by 180-degree bends of
# 45 m radius with short transitions. Counter-clockwise. Flat.
name: oval
full_name: Test oval
start: {x: 0.0, y: 0.0, heading_deg: 0.0}
layout:
  - straight: 75
  - clothoid: 20
  - arc: {radius: 45, length: 121.37, dir: left}
  - clothoid: 20
  - straight: 150
  - clothoid: 20
  - arc: {radius: 45, length: 121.37, dir: left}
  - clothoid: 20
  - straight: 75
width: {left: 6.0, right: 6.0}
curbs:
  - {from: 85, to: 270, side: left, width: 1.2}
  - {from: 85, to: 270, side: right, width: 1.2}
  - {from: 390, to: 575, side: left, width: 1.2}
  - {from: 390, to: 575, side: right, width: 1.2}
runoff: {surface: grass, width: 10.0}
scenery: {trees: true, grandstands: [{from: 0, to: 60, side: right}]}
