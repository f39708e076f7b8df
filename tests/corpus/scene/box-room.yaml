# A known box room for the ray-cast tests: 5 m x 4 m x 2.5 m, exterior walls 0.30 m.
scene: box-room
description: A rectangular room with an open door, a closed door and a glazed window
seed: 11
scanner:
  horizontal_step_deg: 0.5
  vertical_step_deg: 0.5
  vertical_fov_deg: [-60, 90]
  height: 1.20
  range_noise: 0.002
  range_noise_per_m: 0.0001
  max_range: 40.0
  mixed_pixels: true
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: room
    floor: 0.0
    ceiling: 2.50
    outline: [[0, 0], [5, 0], [5, 4], [0, 4]]
openings:
  - {id: D1, type: door, room: room, edge: 1, offset: 1.00, width: 0.90, height: 2.00, state: open, leaf_angle_deg: 90,
     molding: {width: 0.07, depth: 0.015, sides: room}}
  - {id: D2, type: door, room: room, edge: 3, offset: 1.50, width: 0.80, height: 2.00, state: closed, molding: none}
  - {id: W1, type: window, room: room, edge: 0, offset: 2.00, width: 1.20, height: 1.00, sill: 1.00, recess: 0.10,
     glass: true, molding: {width: 0.06, depth: 0.012, sides: room}}
outdoor:
  ground: -0.05
  facades: [{from: [-10, -6], to: [15, -6], height: 10}]
stations:
  - [2.5, 2.0]
  - [1.5, 1.5, 45]
