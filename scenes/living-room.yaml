# tlsbim built-in scene: living-room
# A furnished living room after Valero, Adan & Bosche (Fig. 17, Tables 1-2): one room with
# 16 walls (e0..e15; the paper numbers them 1..16), one 45 deg and one 60 deg wall, a pilaster
# and a protrusion giving short walls, two doors (D1 open, D2 closed), one large window W1 on
# e15 partly behind a curtain, one free column, 3 tables, 5 chairs, 2 wardrobes, 2 baskets.
# Units: metres and degrees; z up. Format: shared/scene-format.md.
scene: living-room
description: "Furnished living room after Valero et al. Fig. 17: one non-rectangular room, 16 walls, 2 doors, a curtained window, a column, 12 tagged items"
seed: 17                                # default seed for noise, slip and RFID draws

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
  start: [3.00, 2.00, 270]              # x, y, yaw_deg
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
  - id: living
    floor: 0.00
    ceiling: 2.60
    outline:                            # vertex, and the wall (edge) starting there
      - [0.00, 0.00]                    # v0   e0  south wall, west part (3.60)
      - [3.60, 0.00]                    # v1   e1  pilaster west face (0.55)
      - [3.60, 0.55]                    # v2   e2  pilaster front (0.80)
      - [4.40, 0.55]                    # v3   e3  pilaster east face (0.55)
      - [4.40, 0.00]                    # v4   e4  south wall, east part, door D1 (2.40)
      - [6.80, 0.00]                    # v5   e5  diagonal wall, 45 deg (1.70)
      - [8.00, 1.20]                    # v6   e6  east wall, two pictures (2.80)
      - [8.00, 4.00]                    # v7   e7  step (0.60)
      - [7.40, 4.00]                    # v8   e8  east wall, north part, door D2 (2.00)
      - [7.40, 6.00]                    # v9   e9  north wall, east part, picture over the sofa (3.20)
      - [4.20, 6.00]                    # v10  e10 protrusion east face (0.55)
      - [4.20, 5.45]                    # v11  e11 protrusion front (1.40)
      - [2.80, 5.45]                    # v12  e12 protrusion west face (0.55)
      - [2.80, 6.00]                    # v13  e13 north wall, west part (2.00)
      - [0.80, 6.00]                    # v14  e14 chamfer, 60 deg (1.61)
      - [0.00, 4.60]                    # v15  e15 west wall, large window W1 (4.60)

openings:
  - id: D1                              # south wall; hinge at x = 4.80, leaf swings north into the room
    type: door
    room: living
    edge: 4
    offset: 0.40
    width: 0.90
    height: 2.05
    state: open
    leaf_angle_deg: 90
    molding: {width: 0.07, depth: 0.015, sides: room}
  - id: D2                              # east wall, north part; y = 4.50 .. 5.40
    type: door
    room: living
    edge: 8
    offset: 0.50
    width: 0.90
    height: 2.05
    state: closed
    molding: {width: 0.07, depth: 0.015, sides: room}
  - id: W1                              # west wall, y = 3.60 .. 1.00; the paper's wall 16
    type: window
    room: living
    edge: 15
    offset: 1.00
    width: 2.60
    height: 1.40
    sill: 0.80
    recess: 0.12
    glass: true
    molding: {width: 0.06, depth: 0.012, sides: room}

columns:
  - {id: K1, shape: box, center: [4.30, 2.60], size: [0.30, 0.30], yaw_deg: 0}  # free-standing, mid-room

catalog:                                # models beyond the built-in catalog
  table-160x80:         {class: table, top: [1.60, 0.80, 0.03], height: 0.74, legs: 4, leg: 0.05}
  coffee-table-100x50:  {class: table, top: [1.00, 0.50, 0.03], height: 0.45, legs: 4, leg: 0.04}

furniture:                              # pose = footprint centre x, y and yaw_deg; all RFID-tagged
  - {fm_id: T1,  model: table-120x80,        room: living, pose: [1.80, 2.30, 0],   tag: E2801170000002A100000001}  # dining table by the window
  - {fm_id: T2,  model: coffee-table-100x50, room: living, pose: [5.60, 4.40, 0],   tag: E2801170000002A100000002}  # coffee table in front of the sofa
  - {fm_id: T3,  model: table-160x80,        room: living, pose: [7.20, 2.60, 90],  tag: E2801170000002A100000003}  # desk along the east wall
  - {fm_id: C1,  model: chair-4leg,          room: living, pose: [1.80, 1.45, 90],  tag: E2801170000002A100000004}  # dining, south side
  - {fm_id: C2,  model: chair-4leg,          room: living, pose: [1.80, 3.15, 270], tag: E2801170000002A100000005}  # dining, north side
  - {fm_id: C3,  model: chair-4leg,          room: living, pose: [0.75, 2.30, 0],   tag: E2801170000002A100000006}  # dining, west side
  - {fm_id: C4,  model: chair-5star,         room: living, pose: [6.35, 2.20, 0],   tag: E2801170000002A100000007}  # at the desk
  - {fm_id: C5,  model: chair-5star,         room: living, pose: [6.35, 3.00, 0],   tag: E2801170000002A100000008}  # at the desk
  - {fm_id: WR1, model: wardrobe-100,        room: living, pose: [0.57, 0.37, 0],   tag: E2801170000002A100000009}  # south-west corner, 0.07 from both walls
  - {fm_id: WR2, model: wardrobe-100,        room: living, pose: [1.80, 5.63, 180], tag: E2801170000002A10000000A}  # against the north wall (e13)
  - {fm_id: B1,  model: basket-round,        room: living, pose: [7.50, 1.40, 0],   tag: E2801170000002A10000000B}  # by the desk
  - {fm_id: B2,  model: basket-square,       room: living, pose: [4.00, 5.05, 0],   tag: E2801170000002A10000000C}  # beside the sofa

clutter:                                # untagged things that must not become walls or furniture
  - {type: box, room: living, center: [5.60, 5.45, 0.40], size: [2.00, 0.90, 0.80], yaw_deg: 0}  # sofa against the north wall
  - {type: curtain, opening: W1, cover: 0.35}
  - {type: picture, room: living, edge: 6, offset: 0.40, width: 0.80, height: 0.60, bottom: 1.30, depth: 0.02}  # the paper's wall 7: two paintings
  - {type: picture, room: living, edge: 6, offset: 1.60, width: 0.80, height: 0.60, bottom: 1.30, depth: 0.02}
  - {type: picture, room: living, edge: 9, offset: 1.20, width: 1.20, height: 0.70, bottom: 1.25, depth: 0.025}  # over the sofa
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}

outdoor:                                # what rays leaving through glass or open doors hit
  ground: -0.05
  facades:
    - {from: [-12.00, -8.00], to: [-12.00, 14.00], height: 10.0}

stations:                               # scan plan, in driving order: x, y
  - [2.90, 1.00]    #  0  south-west, between the dining set and the pilaster
  - [5.50, 1.50]    #  1  south-east, inside door D1
  - [5.50, 3.50]    #  2  east, in front of the desk
  - [3.20, 3.80]    #  3  centre-north, west of the column
  - [1.30, 4.30]    #  4  north-west, by the chamfer and the window
