# Registration trap (issue 10): a room reached only through one door from a corridor. The
# room's stations see the corridor, and the corridor's the room, through that door alone, so
# a match that slides along the wall fits the few points it shares nearly as well as the true
# one. A station is either placed right or reported unverified, never 0.5 m off in silence.
scene: trap-one-door
description: "A 12 m corridor and a 5 x 4 m office behind its one open door; stations along the corridor, through the door and back"
seed: 41
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: corridor
    floor: 0.00
    ceiling: 2.80
    outline: [[0.00, 0.00], [12.00, 0.00], [12.00, 2.20], [0.00, 2.20]]
  - id: office
    floor: 0.00
    ceiling: 2.80
    outline: [[3.50, 2.35], [8.50, 2.35], [8.50, 6.35], [3.50, 6.35]]
openings:
  - {id: D1, type: door, room: office, edge: 0, offset: 2.00, width: 0.90, height: 2.05, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: W1, type: window, room: office, edge: 2, offset: 1.50, width: 2.00, height: 1.40, sill: 0.90, recess: 0.15, glass: true,
     molding: {width: 0.06, depth: 0.012, sides: room}}
clutter:
  - {type: box, room: office, center: [7.60, 3.30, 0.37], size: [1.40, 0.70, 0.74], yaw_deg: 0}   # desk
  - {type: box, room: office, center: [3.95, 5.60, 1.00], size: [0.60, 1.20, 2.00], yaw_deg: 0}   # cabinet
  - {type: box, room: corridor, center: [10.50, 0.30, 0.45], size: [1.20, 0.40, 0.90], yaw_deg: 0}  # bench
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
outdoor:
  ground: -0.05
  facades: [{from: [-10.0, 14.0], to: [25.0, 14.0], height: 10.0}]
robot:
  start: [1.50, 1.10, 0]
stations:
  - [1.50, 1.10]   # 0 corridor, west
  - [4.60, 1.10]   # 1 corridor
  - [5.95, 1.45]   # 2 corridor, in front of the door
  - [5.95, 3.30]   # 3 office, just inside
  - [7.30, 5.40]   # 4 office, north-east
  - [5.40, 4.80]   # 5 office, west of the door (the leg back out passes the door, not the wall)
  - [6.23, 1.00]   # 6 corridor, back out through the door (the leg crosses it on its axis)
  - [8.80, 1.10]   # 7 corridor
  - [11.00, 1.10]  # 8 corridor, east end
