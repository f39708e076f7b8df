# Openings the built-in scenes do not have (issue 12), for the opening stage's tests: a
# recessed window without molding, two windows of different sizes in one wall, a passage
# without a leaf into a room nobody scanned, a closed door in a wall seen from one side only,
# a wardrobe standing in front of a wall and a picture on one (neither is an opening).
scene: openings-room
description: "A 6 x 4.5 m hall: windows with and without molding, a passage, a closed door, a wardrobe and a picture"
seed: 57
scanner:
  horizontal_step_deg: 0.20
  vertical_step_deg: 0.20
  vertical_fov_deg: [-60, 90]
  height: 1.50
  range_noise: 0.002
  range_noise_per_m: 0.0001
  max_range: 40.0
  mixed_pixels: true
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: hall
    floor: 0.00
    ceiling: 2.70
    outline: [[0.00, 0.00], [6.00, 0.00], [6.00, 4.50], [0.00, 4.50]]
  - id: store                           # behind the passage; no station stands in it
    floor: 0.00
    ceiling: 2.70
    outline: [[6.15, 0.00], [8.65, 0.00], [8.65, 4.50], [6.15, 4.50]]
openings:
  - {id: W2, type: window, room: hall, edge: 0, offset: 0.80, width: 1.60, height: 1.45, sill: 0.80, recess: 0.12, glass: true,
     molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W3, type: window, room: hall, edge: 0, offset: 3.40, width: 0.80, height: 1.00, sill: 1.00, recess: 0.12, glass: true,
     molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: P1, type: passage, room: hall, edge: 1, offset: 2.80, width: 1.00, height: 2.10, molding: none}
  - {id: W1, type: window, room: hall, edge: 2, offset: 0.80, width: 1.20, height: 1.20, sill: 0.90, recess: 0.15, glass: true,
     molding: none}
  - {id: D2, type: door, room: hall, edge: 3, offset: 1.50, width: 0.90, height: 2.05, state: closed,
     molding: {width: 0.07, depth: 0.015, sides: room}}
clutter:
  - {type: box, room: hall, center: [1.50, 4.18, 1.00], size: [1.00, 0.60, 2.00], yaw_deg: 0}   # a wardrobe against the north wall
  - {type: picture, room: hall, edge: 3, offset: 3.00, width: 0.80, height: 0.60, bottom: 1.30, depth: 0.02}
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
outdoor:
  ground: -0.05
  facades: [{from: [-10.0, -8.0], to: [20.0, -8.0], height: 10.0}, {from: [-10.0, 12.0], to: [20.0, 12.0], height: 10.0}]
robot:
  start: [1.50, 1.50, 0]
stations:
  - [1.50, 1.50]
  - [4.50, 2.30]
  - [3.00, 3.40]
