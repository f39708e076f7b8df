# tlsbim built-in scene: school-floor
# One storey of a school: five 7.0 x 6.0 m classrooms side by side along a 2.5 m corridor
# (x 0 .. 35.6), 0.15 m walls between neighbours and onto the corridor, 0.30 m outer walls.
# Each classroom: an open door D1..D5 onto the corridor (edge 0, leaf into the classroom),
# three facade windows on edge 2, three desks, 6-7 chairs; 4 baskets, 2 wardrobes,
# 2 corridor columns. Scan path: corridor station in front of each door, through the door
# on its axis, 4-5 stations inside, back out on the same axis to a corridor station.
# Units: metres and degrees; z up. Format: shared/scene-format.md.
scene: school-floor
description: "One school storey: five classrooms on a 2.5 m corridor, 5 open doors, 15 facade windows, 2 corridor columns, 54 tagged items"
seed: 23                                # default seed for noise, slip and RFID draws

scanner:                                # the TLS model, given at its default values
  horizontal_step_deg: 0.20
  vertical_step_deg: 0.20
  vertical_fov_deg: [-60, 90]
  height: 1.50
  range_noise: 0.002
  range_noise_per_m: 0.0001
  max_range: 40.0
  mixed_pixels: true

robot:
  start: [2.00, 1.20, 0]                # x, y, yaw_deg
  odometry_drift: {distance_pct: 2.00, yaw_deg_per_m: 1.00}
  max_speed: 0.50                       # m/s

rfid:
  read_range: 6.00
  wall_attenuation_db: 12

walls:
  thickness: 0.15                       # interior (shared) walls
  exterior_thickness: 0.30              # edges with no room on the other side

rooms:                                  # outline = interior wall faces, counter-clockwise;
                                        # edge i runs from vertex i to vertex i+1
  - id: corridor                        # e0 south (exterior), e1 east, e2 north (faces all 5 classrooms), e3 west
    floor: 0.00
    ceiling: 3.00
    outline: [[0.00, 0.00], [35.60, 0.00], [35.60, 2.50], [0.00, 2.50]]
  - id: classroom-1                     # e0 south (corridor, door), e1 east, e2 north (facade, 3 windows), e3 west
    floor: 0.00
    ceiling: 3.00
    outline: [[0.00, 2.65], [7.00, 2.65], [7.00, 8.65], [0.00, 8.65]]
  - id: classroom-2
    floor: 0.00
    ceiling: 3.00
    outline: [[7.15, 2.65], [14.15, 2.65], [14.15, 8.65], [7.15, 8.65]]
  - id: classroom-3
    floor: 0.00
    ceiling: 3.00
    outline: [[14.30, 2.65], [21.30, 2.65], [21.30, 8.65], [14.30, 8.65]]
  - id: classroom-4
    floor: 0.00
    ceiling: 3.00
    outline: [[21.45, 2.65], [28.45, 2.65], [28.45, 8.65], [21.45, 8.65]]
  - id: classroom-5
    floor: 0.00
    ceiling: 3.00
    outline: [[28.60, 2.65], [35.60, 2.65], [35.60, 8.65], [28.60, 8.65]]

openings:
  # doors: one per classroom on its corridor edge 0; open, the leaf swings into the classroom, hinged at the offset (west) side
  - {id: D1, type: door, room: classroom-1, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 90,  molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: D2, type: door, room: classroom-2, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 85,  molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: D3, type: door, room: classroom-3, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 95,  molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: D4, type: door, room: classroom-4, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 90,  molding: {width: 0.07, depth: 0.015, sides: both}}
  - {id: D5, type: door, room: classroom-5, edge: 0, offset: 5.50, width: 1.00, height: 2.10, state: open, leaf_angle_deg: 100, molding: {width: 0.07, depth: 0.015, sides: both}}
  # windows: three per classroom on the facade edge 2 (runs east to west), offsets 0.90 / 2.80 / 4.70
  - {id: W1,  type: window, room: classroom-1, edge: 2, offset: 0.90, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W2,  type: window, room: classroom-1, edge: 2, offset: 2.80, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W3,  type: window, room: classroom-1, edge: 2, offset: 4.70, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W4,  type: window, room: classroom-2, edge: 2, offset: 0.90, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W5,  type: window, room: classroom-2, edge: 2, offset: 2.80, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W6,  type: window, room: classroom-2, edge: 2, offset: 4.70, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W7,  type: window, room: classroom-3, edge: 2, offset: 0.90, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W8,  type: window, room: classroom-3, edge: 2, offset: 2.80, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W9,  type: window, room: classroom-3, edge: 2, offset: 4.70, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W10, type: window, room: classroom-4, edge: 2, offset: 0.90, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W11, type: window, room: classroom-4, edge: 2, offset: 2.80, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W12, type: window, room: classroom-4, edge: 2, offset: 4.70, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W13, type: window, room: classroom-5, edge: 2, offset: 0.90, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W14, type: window, room: classroom-5, edge: 2, offset: 2.80, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
  - {id: W15, type: window, room: classroom-5, edge: 2, offset: 4.70, width: 1.40, height: 1.50, sill: 0.90, recess: 0.15, glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}

columns:
  - {id: K1, shape: circle, center: [14.65, 1.75], radius: 0.15}  # corridor, 1.5 m east of door D2
  - {id: K2, shape: box, center: [28.95, 1.75], size: [0.30, 0.30], yaw_deg: 0}  # corridor, 1.5 m east of door D4

catalog:                                # models beyond the built-in catalog
  table-140x70:  {class: table, top: [1.40, 0.70, 0.03], height: 0.76, legs: 4, leg: 0.05}

furniture:                              # pose = footprint centre x, y and yaw_deg; all RFID-tagged
  # --- classroom-1 ---
  - {fm_id: T01,  model: table-140x70,  room: classroom-1, pose: [1.20, 7.15, 0],    tag: E2801170000002B100000001}  # three desks in a row under the windows
  - {fm_id: T02,  model: table-140x70,  room: classroom-1, pose: [3.10, 7.15, 0],    tag: E2801170000002B100000002}
  - {fm_id: T03,  model: table-140x70,  room: classroom-1, pose: [5.00, 7.15, 0],    tag: E2801170000002B100000003}
  - {fm_id: C01,  model: chair-4leg,    room: classroom-1, pose: [0.85, 6.40, 90],   tag: E2801170000002B100000004}
  - {fm_id: C02,  model: chair-4leg,    room: classroom-1, pose: [1.55, 6.40, 90],   tag: E2801170000002B100000005}
  - {fm_id: C03,  model: chair-4leg,    room: classroom-1, pose: [2.75, 6.40, 90],   tag: E2801170000002B100000006}
  - {fm_id: C04,  model: chair-4leg,    room: classroom-1, pose: [3.45, 6.40, 90],   tag: E2801170000002B100000007}
  - {fm_id: C05,  model: chair-4leg,    room: classroom-1, pose: [4.65, 6.40, 90],   tag: E2801170000002B100000008}
  - {fm_id: C06,  model: chair-4leg,    room: classroom-1, pose: [5.35, 6.40, 90],   tag: E2801170000002B100000009}
  - {fm_id: C07,  model: chair-5star,   room: classroom-1, pose: [3.10, 7.95, 270],  tag: E2801170000002B10000000A}  # across the middle desk
  - {fm_id: B01,  model: basket-round,  room: classroom-1, pose: [0.30, 2.95, 0],    tag: E2801170000002B10000000B}  # south-west corner
  - {fm_id: WR01, model: wardrobe-100,  room: classroom-1, pose: [6.63, 8.08, 90],   tag: E2801170000002B10000000C}  # north-east corner
  # --- classroom-2 ---
  - {fm_id: T04,  model: table-140x70,  room: classroom-2, pose: [8.35, 7.15, 0],    tag: E2801170000002B10000000D}  # three desks in a row under the windows
  - {fm_id: T05,  model: table-140x70,  room: classroom-2, pose: [10.25, 7.15, 0],   tag: E2801170000002B10000000E}
  - {fm_id: T06,  model: table-140x70,  room: classroom-2, pose: [12.15, 7.15, 0],   tag: E2801170000002B10000000F}
  - {fm_id: C08,  model: chair-4leg,    room: classroom-2, pose: [8.00, 6.40, 90],   tag: E2801170000002B100000010}
  - {fm_id: C09,  model: chair-4leg,    room: classroom-2, pose: [8.70, 6.40, 90],   tag: E2801170000002B100000011}
  - {fm_id: C10,  model: chair-4leg,    room: classroom-2, pose: [9.90, 6.40, 90],   tag: E2801170000002B100000012}
  - {fm_id: C11,  model: chair-4leg,    room: classroom-2, pose: [10.60, 6.40, 90],  tag: E2801170000002B100000013}
  - {fm_id: C12,  model: chair-4leg,    room: classroom-2, pose: [11.80, 6.40, 90],  tag: E2801170000002B100000014}
  - {fm_id: C13,  model: chair-4leg,    room: classroom-2, pose: [12.50, 6.40, 90],  tag: E2801170000002B100000015}
  - {fm_id: C14,  model: chair-5star,   room: classroom-2, pose: [10.25, 7.95, 270], tag: E2801170000002B100000016}  # across the middle desk
  - {fm_id: B02,  model: basket-square, room: classroom-2, pose: [7.45, 2.95, 0],    tag: E2801170000002B100000017}  # south-west corner
  # --- classroom-3 ---
  - {fm_id: T07,  model: table-140x70,  room: classroom-3, pose: [15.50, 7.15, 0],   tag: E2801170000002B100000018}  # three desks in a row under the windows
  - {fm_id: T08,  model: table-140x70,  room: classroom-3, pose: [17.40, 7.15, 0],   tag: E2801170000002B100000019}
  - {fm_id: T09,  model: table-140x70,  room: classroom-3, pose: [19.30, 7.15, 0],   tag: E2801170000002B10000001A}
  - {fm_id: C15,  model: chair-4leg,    room: classroom-3, pose: [15.15, 6.40, 90],  tag: E2801170000002B10000001B}
  - {fm_id: C16,  model: chair-4leg,    room: classroom-3, pose: [15.85, 6.40, 90],  tag: E2801170000002B10000001C}
  - {fm_id: C17,  model: chair-4leg,    room: classroom-3, pose: [17.05, 6.40, 90],  tag: E2801170000002B10000001D}
  - {fm_id: C18,  model: chair-4leg,    room: classroom-3, pose: [17.75, 6.40, 90],  tag: E2801170000002B10000001E}
  - {fm_id: C19,  model: chair-4leg,    room: classroom-3, pose: [18.95, 6.40, 90],  tag: E2801170000002B10000001F}
  - {fm_id: C20,  model: chair-4leg,    room: classroom-3, pose: [19.65, 6.40, 90],  tag: E2801170000002B100000020}
  - {fm_id: C21,  model: chair-5star,   room: classroom-3, pose: [17.40, 7.95, 270], tag: E2801170000002B100000021}  # across the middle desk
  - {fm_id: B03,  model: basket-round,  room: classroom-3, pose: [14.60, 2.95, 0],   tag: E2801170000002B100000022}  # south-west corner
  # --- classroom-4 ---
  - {fm_id: T10,  model: table-140x70,  room: classroom-4, pose: [22.65, 7.15, 0],   tag: E2801170000002B100000023}  # three desks in a row under the windows
  - {fm_id: T11,  model: table-140x70,  room: classroom-4, pose: [24.55, 7.15, 0],   tag: E2801170000002B100000024}
  - {fm_id: T12,  model: table-140x70,  room: classroom-4, pose: [26.45, 7.15, 0],   tag: E2801170000002B100000025}
  - {fm_id: C22,  model: chair-4leg,    room: classroom-4, pose: [22.30, 6.40, 90],  tag: E2801170000002B100000026}
  - {fm_id: C23,  model: chair-4leg,    room: classroom-4, pose: [23.00, 6.40, 90],  tag: E2801170000002B100000027}
  - {fm_id: C24,  model: chair-4leg,    room: classroom-4, pose: [24.20, 6.40, 90],  tag: E2801170000002B100000028}
  - {fm_id: C25,  model: chair-4leg,    room: classroom-4, pose: [24.90, 6.40, 90],  tag: E2801170000002B100000029}
  - {fm_id: C26,  model: chair-4leg,    room: classroom-4, pose: [26.45, 6.40, 90],  tag: E2801170000002B10000002A}
  - {fm_id: C27,  model: chair-5star,   room: classroom-4, pose: [24.55, 7.95, 270], tag: E2801170000002B10000002B}  # across the middle desk
  - {fm_id: B04,  model: basket-square, room: classroom-4, pose: [21.75, 2.95, 0],   tag: E2801170000002B10000002C}  # south-west corner
  # --- classroom-5 ---
  - {fm_id: T13,  model: table-140x70,  room: classroom-5, pose: [29.80, 7.15, 0],   tag: E2801170000002B10000002D}  # three desks in a row under the windows
  - {fm_id: T14,  model: table-140x70,  room: classroom-5, pose: [31.70, 7.15, 0],   tag: E2801170000002B10000002E}
  - {fm_id: T15,  model: table-140x70,  room: classroom-5, pose: [33.60, 7.15, 0],   tag: E2801170000002B10000002F}
  - {fm_id: C28,  model: chair-4leg,    room: classroom-5, pose: [29.45, 6.40, 90],  tag: E2801170000002B100000030}
  - {fm_id: C29,  model: chair-4leg,    room: classroom-5, pose: [30.15, 6.40, 90],  tag: E2801170000002B100000031}
  - {fm_id: C30,  model: chair-4leg,    room: classroom-5, pose: [31.35, 6.40, 90],  tag: E2801170000002B100000032}
  - {fm_id: C31,  model: chair-4leg,    room: classroom-5, pose: [32.05, 6.40, 90],  tag: E2801170000002B100000033}
  - {fm_id: C32,  model: chair-4leg,    room: classroom-5, pose: [33.60, 6.40, 90],  tag: E2801170000002B100000034}
  - {fm_id: C33,  model: chair-5star,   room: classroom-5, pose: [31.70, 7.95, 270], tag: E2801170000002B100000035}  # across the middle desk
  - {fm_id: WR02, model: wardrobe-100,  room: classroom-5, pose: [35.23, 8.08, 90],  tag: E2801170000002B100000036}  # north-east corner

clutter:                                # untagged things that must not become walls or furniture
  - {type: skirting, rooms: all, height: 0.10, depth: 0.015}

outdoor:                                # what rays leaving through glass or open doors hit
  ground: -0.05
  facades:
    - {from: [-10.00, 24.00], to: [46.00, 24.00], height: 12.0}

stations:                               # scan plan, in driving order: x, y
  - [6.00, 1.70]    #  0  C1 corridor, in front of door D1
  - [6.00, 4.05]    #  1  classroom-1, just inside D1
  - [1.10, 3.75]    #  2  classroom-1
  - [1.10, 5.45]    #  3  classroom-1
  - [3.50, 5.15]    #  4  classroom-1
  - [6.00, 5.35]    #  5  classroom-1, on the door axis, to leave
  - [6.00, 0.70]    #  6  E1 corridor, back out through D1
  - [13.15, 1.70]   #  7  C2 corridor, in front of door D2
  - [13.15, 4.05]   #  8  classroom-2, just inside D2
  - [8.35, 3.95]    #  9  classroom-2
  - [10.65, 5.25]   # 10  classroom-2
  - [13.15, 5.35]   # 11  classroom-2, on the door axis, to leave
  - [13.15, 0.70]   # 12  E2 corridor, back out through D2
  - [20.30, 1.70]   # 13  C3 corridor, in front of door D3
  - [20.30, 4.05]   # 14  classroom-3, just inside D3
  - [15.50, 3.95]   # 15  classroom-3
  - [17.80, 5.25]   # 16  classroom-3
  - [20.30, 5.35]   # 17  classroom-3, on the door axis, to leave
  - [20.30, 0.70]   # 18  E3 corridor, back out through D3
  - [27.45, 1.70]   # 19  C4 corridor, in front of door D4
  - [27.45, 4.05]   # 20  classroom-4, just inside D4
  - [22.65, 3.95]   # 21  classroom-4
  - [24.95, 5.25]   # 22  classroom-4
  - [27.45, 5.35]   # 23  classroom-4, on the door axis, to leave
  - [27.45, 0.70]   # 24  E4 corridor, back out through D4
  - [34.60, 1.70]   # 25  C5 corridor, in front of door D5
  - [34.60, 4.05]   # 26  classroom-5, just inside D5
  - [29.80, 3.95]   # 27  classroom-5
  - [32.10, 5.25]   # 28  classroom-5
  - [34.60, 5.35]   # 29  classroom-5, on the door axis, last station
