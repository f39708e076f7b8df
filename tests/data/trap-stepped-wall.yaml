# Structure trap (issue 10): a room whose east wall steps out 0.12 m half way along, the
# step's face turned away from both stations (they stand south of it). Nothing of the step
# can be seen, yet the two halves of the wall are 0.12 m apart: the outline keeps both halves
# and closes across the step as an unobserved face, said so, instead of one wall drawn 2 deg
# askew through both or one half dropped in silence.
scene: trap-stepped-wall
description: "A 5 x 4 m room whose east wall steps out 0.12 m at y = 2 m, the step facing away from the stations"
seed: 53
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: room
    floor: 0.00
    ceiling: 2.60
    outline: [[0.00, 0.00], [5.00, 0.00], [5.00, 2.00], [5.12, 2.00], [5.12, 4.00], [0.00, 4.00]]
openings:
  - {id: D1, type: door, room: room, edge: 5, offset: 1.20, width: 0.90, height: 2.05, state: closed,
     molding: {width: 0.07, depth: 0.015, sides: room}}
clutter:
  - {type: box, room: room, center: [1.00, 3.40, 0.37], size: [1.40, 0.70, 0.74], yaw_deg: 0}   # desk
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
outdoor:
  ground: -0.05
  facades: [{from: [-10.0, -8.0], to: [15.0, -8.0], height: 10.0}]
stations:
  - [2.60, 1.90]
  - [1.40, 0.90, 45]
