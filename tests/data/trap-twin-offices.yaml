# Registration trap (issue 10): two near-identical offices side by side off a corridor, each
# reached through its own open door, a closed door between them. The offices look alike from
# inside: a feature match can lay one on the other, and only the corridor scans beside them
# (free space) and the odometry tell them apart. The tests also drive the plan in another
# order (both offices first), so that the office groups meet the rest late.
scene: trap-twin-offices
description: "Two identical 5 x 4 m offices on a 13 m corridor, each behind its own open door, a closed door between them"
seed: 43
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: corridor
    floor: 0.00
    ceiling: 2.80
    outline: [[0.00, 0.00], [13.00, 0.00], [13.00, 2.20], [0.00, 2.20]]
  - id: office-a
    floor: 0.00
    ceiling: 2.80
    outline: [[1.00, 2.35], [6.00, 2.35], [6.00, 6.35], [1.00, 6.35]]
  - id: office-b
    floor: 0.00
    ceiling: 2.80
    outline: [[6.15, 2.35], [11.15, 2.35], [11.15, 6.35], [6.15, 6.35]]
openings:
  - {id: DA, type: door, room: office-a, edge: 0, offset: 3.60, width: 0.90, height: 2.05, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: DB, type: door, room: office-b, edge: 0, offset: 3.60, width: 0.90, height: 2.05, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: DAB, type: door, room: office-a, edge: 1, offset: 2.50, width: 0.90, height: 2.05, state: closed,
     molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: WA, type: window, room: office-a, edge: 2, offset: 1.50, width: 2.00, height: 1.40, sill: 0.90, recess: 0.15, glass: true,
     molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: WB, type: window, room: office-b, edge: 2, offset: 1.50, width: 2.00, height: 1.40, sill: 0.90, recess: 0.15, glass: true,
     molding: {width: 0.06, depth: 0.012, sides: room}}
clutter:
  - {type: box, room: office-a, center: [2.00, 3.10, 0.37], size: [1.40, 0.70, 0.74], yaw_deg: 0}  # desk
  - {type: box, room: office-b, center: [7.15, 3.10, 0.37], size: [1.40, 0.70, 0.74], yaw_deg: 0}  # the same desk
  - {type: box, room: office-a, center: [1.45, 5.60, 1.00], size: [0.60, 1.20, 2.00], yaw_deg: 0}  # cabinet
  - {type: box, room: office-b, center: [6.60, 5.60, 1.00], size: [0.60, 1.20, 2.00], yaw_deg: 0}  # the same cabinet
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
outdoor:
  ground: -0.05
  facades: [{from: [-10.0, 14.0], to: [25.0, 14.0], height: 10.0}]
robot:
  start: [1.50, 1.10, 0]
stations:
  - [1.50, 1.10]   # 0 corridor, west
  - [5.05, 1.45]   # 1 corridor, in front of door DA
  - [5.05, 3.30]   # 2 office A, just inside
  - [4.40, 5.20]   # 3 office A (the leg back out passes door DA)
  - [5.33, 1.00]   # 4 corridor, back out of A (the leg crosses door DA on its axis)
  - [10.20, 1.45]  # 5 corridor, in front of door DB
  - [10.20, 3.30]  # 6 office B, just inside
  - [9.55, 5.20]   # 7 office B, as station 3 in A (the leg back out passes door DB)
  - [10.48, 1.00]  # 8 corridor, back out of B (the leg crosses door DB on its axis)
  - [12.20, 1.10]  # 9 corridor, east end
