# Structure trap (issue 10): the corridor's west end is 6 m from its nearest station, so at
# 1 deg steps its walls are seen at a grazing angle with columns half a metre apart, and the
# top view runs jagged there; the classroom behind the corridor's north wall shows that
# wall's far face, 0.15 m behind the near one. The corridor must come out as four walls.
scene: trap-far-end-corridor
description: "A 16 m x 2.5 m corridor whose west end is 6 m from the nearest station, a room behind its north wall through one open door"
seed: 53
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: corridor
    floor: 0.00
    ceiling: 3.00
    outline: [[0.00, 0.00], [16.00, 0.00], [16.00, 2.50], [0.00, 2.50]]
  - id: room
    floor: 0.00
    ceiling: 3.00
    outline: [[0.00, 2.65], [7.00, 2.65], [7.00, 8.65], [0.00, 8.65]]
openings:
  - {id: D1, type: door, room: room, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: both}}
clutter:
  - {type: box, room: corridor, center: [12.00, 0.30, 0.45], size: [1.20, 0.40, 0.90], yaw_deg: 0}  # bench
  - {type: skirting, rooms: all, height: 0.10, depth: 0.015}
robot:
  start: [6.00, 1.70, 0]
stations:
  - [6.00, 1.70]   # 0 corridor, in front of the door
  - [6.00, 4.05]   # 1 room, just inside
  - [1.10, 3.75]   # 2 room, south-west
  - [3.50, 5.15]   # 3 room
  - [6.00, 5.35]   # 4 room, on the door axis, to leave
  - [6.00, 0.70]   # 5 corridor, back out through the door
  - [11.00, 1.50]  # 6 corridor, east
