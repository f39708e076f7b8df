# A 5 m x 4 m room with three tagged pieces of furniture and three stations: the scanning
# session tests drive the whole station through the simulators here. Coarse scanner steps
# keep each scan small (about 50 k rays); every tag is within 4 m of every station, so
# each inventory reads all three.
scene: station-room
description: One room, three stations, three RFID-tagged pieces of furniture
seed: 23
scanner:
  horizontal_step_deg: 1.0
  vertical_step_deg: 1.0
  vertical_fov_deg: [-60, 90]
  height: 1.20
  range_noise: 0.002
  range_noise_per_m: 0.0001
  max_range: 40.0
  mixed_pixels: true
robot:
  start: [1.00, 1.00, 0]
  odometry_drift: {distance_pct: 2.00, yaw_deg_per_m: 1.00}
  max_speed: 0.50
rfid:
  read_range: 8.00
  wall_attenuation_db: 12
walls: {thickness: 0.15, exterior_thickness: 0.30}
rooms:
  - id: room
    floor: 0.0
    ceiling: 2.50
    outline: [[0, 0], [5, 0], [5, 4], [0, 4]]
openings:
  - {id: D1, type: door, room: room, edge: 1, offset: 1.00, width: 0.90, height: 2.00, state: closed, molding: none}
furniture:
  - {fm_id: T1, model: table-120x80, room: room, pose: [2.50, 3.00, 0], tag: E2801170000002A1000000A1}
  - {fm_id: C1, model: chair-4leg, room: room, pose: [2.50, 2.30, 90], tag: E2801170000002A1000000A2}
  - {fm_id: C2, model: chair-4leg, room: room, pose: [3.60, 3.00, 180], tag: E2801170000002A1000000A3}
stations:
  - [2.0, 1.2]
  - [3.8, 1.5, 90]
  - [1.2, 1.9]   # the straight leg from station 1 clears chair C1 by 0.37 m (odometry drifts 2 %/m)
