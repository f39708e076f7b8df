# Furniture the built-in scenes do not have (issue 13), for the recognisers' tests: a chair
# drawn up to a table (2 cm from its top's edge: the scene validator refuses a chair under a
# table, as it keeps one box per item), two identical tables side by side, a wardrobe in a corner touching both
# walls, a basket against a column, and a basket in the store next door whose tag the office's
# stations read through the wall. (An item tagged in the records but absent is added by the test.)
scene: furniture-room
description: "A 6 x 4.5 m office and a 3 x 4.5 m store: chair under a table, twin tables, corner wardrobe, basket by a column"
seed: 61
scanner:
  horizontal_step_deg: 0.20
  vertical_step_deg: 0.20
  vertical_fov_deg: [-60, 90]
  height: 1.50
  range_noise: 0.002
  range_noise_per_m: 0.0001
  max_range: 40.0
  mixed_pixels: true
rfid:
  read_range: 6.00
  wall_attenuation_db: 12
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: office
    floor: 0.00
    ceiling: 2.70
    outline: [[0.00, 0.00], [6.00, 0.00], [6.00, 4.50], [0.00, 4.50]]
  - id: store
    floor: 0.00
    ceiling: 2.70
    outline: [[6.15, 0.00], [9.15, 0.00], [9.15, 4.50], [6.15, 4.50]]
openings:
  - {id: D1, type: door, room: office, edge: 1, offset: 2.10, width: 0.90, height: 2.05, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: room}}
columns:
  - {id: K1, shape: circle, center: [3.00, 3.60], radius: 0.15}
furniture:
  - {fm_id: T1, model: table-120x80,  room: office, pose: [1.50, 3.00, 0],   tag: E2801170000002C100000001}
  - {fm_id: C1, model: chair-4leg,    room: office, pose: [1.50, 2.355, 90], tag: E2801170000002C100000002}  # drawn up to T1: seat 2 cm from its top
  - {fm_id: T2, model: table-120x80,  room: office, pose: [4.00, 0.90, 0],   tag: E2801170000002C100000003}  # twin tables, 2 cm apart
  - {fm_id: T3, model: table-120x80,  room: office, pose: [4.00, 1.72, 0],   tag: E2801170000002C100000004}
  - {fm_id: WR1, model: wardrobe-100, room: office, pose: [5.495, 4.195, 180], tag: E2801170000002C100000005}  # north-east corner, 5 mm from both walls
  - {fm_id: B1, model: basket-round,  room: office, pose: [3.30, 3.60, 0],   tag: E2801170000002C100000006}  # against the column
  - {fm_id: B2, model: basket-square, room: store,  pose: [7.00, 3.80, 0],   tag: E2801170000002C100000007}  # read from the office through the wall
clutter:
  - {type: skirting, rooms: all, height: 0.08, depth: 0.012}
robot:
  start: [1.50, 1.20, 0]
stations:        # in driving order, each leg a straight line (the last through door D1)
  - [1.50, 1.20]
  - [2.60, 2.20]
  - [4.60, 3.00]
  - [7.70, 2.00]
