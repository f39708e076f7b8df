# Registration trap (issue 10): a long corridor with few features along its axis. Two scans
# of it slide along each other almost freely; what holds them is a pilaster, a cabinet, a
# bench (one of them within reach of every pair of neighbouring stations) and the end walls
# far away. A station is either placed right or reported unverified.
scene: trap-long-corridor
description: "A 30 m x 2 m corridor with one pilaster, a cabinet, a bench and two closed doors; six stations along its axis"
seed: 47
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: corridor
    floor: 0.00
    ceiling: 2.70
    outline: [[0.00, 0.00], [14.75, 0.00], [14.75, 0.25], [15.25, 0.25], [15.25, 0.00], [30.00, 0.00], [30.00, 2.00], [0.00, 2.00]]
openings:
  - {id: D1, type: door, room: corridor, edge: 6, offset: 21.50, width: 0.90, height: 2.05, state: closed,
     molding: {width: 0.07, depth: 0.015, sides: room}}
  - {id: D2, type: door, room: corridor, edge: 6, offset: 8.00, width: 0.90, height: 2.05, state: closed,
     molding: {width: 0.07, depth: 0.015, sides: room}}
clutter:
  - {type: box, room: corridor, center: [24.00, 0.25, 0.45], size: [1.20, 0.40, 0.90], yaw_deg: 0}  # bench
  - {type: box, room: corridor, center: [6.00, 1.70, 0.90], size: [1.00, 0.50, 1.80], yaw_deg: 0}   # cabinet
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
robot:
  start: [2.50, 1.00, 0]
stations:
  - [2.50, 1.00]
  - [7.50, 1.00]
  - [12.50, 1.00]
  - [17.50, 1.00]
  - [22.50, 1.00]
  - [27.50, 1.00]
