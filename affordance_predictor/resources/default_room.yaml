# The default room: 4 x 4 m, a table for four in the middle, a big shelf (4 levels) against
# the x = 0 wall and a small shelf (2 levels) against the y = 0 wall. Sizes are typical
# household figures (table 0.74 m high, 1.4 x 0.85 m; shelves 0.34-0.36 m deep).
# Surface frames: origin at the centre of the top, u along the first size axis.
name: default_room
room: {size_x: 4.0, size_y: 4.0}
surfaces:
  - {name: table, kind: table, center: [2.0, 2.2], yaw_deg: 0.0, height: 0.74, size: [1.4, 0.85],
     seats: [[1.65, 1.55], [2.35, 1.55], [1.65, 2.85], [2.35, 2.85]]}
  - {name: big_shelf_1, kind: shelf, center: [0.2, 2.0], yaw_deg: 90.0, height: 0.40, size: [1.2, 0.36]}
  - {name: big_shelf_2, kind: shelf, center: [0.2, 2.0], yaw_deg: 90.0, height: 0.75, size: [1.2, 0.36]}
  - {name: big_shelf_3, kind: shelf, center: [0.2, 2.0], yaw_deg: 90.0, height: 1.10, size: [1.2, 0.36]}
  - {name: big_shelf_4, kind: shelf, center: [0.2, 2.0], yaw_deg: 90.0, height: 1.45, size: [1.2, 0.36]}
  - {name: small_shelf_1, kind: shelf, center: [3.0, 0.19], yaw_deg: 0.0, height: 0.45, size: [0.7, 0.34]}
  - {name: small_shelf_2, kind: shelf, center: [3.0, 0.19], yaw_deg: 0.0, height: 0.85, size: [0.7, 0.34]}
obstacles:   # footprints that a walking person keeps clear of
  - {name: table, center: [2.0, 2.2], yaw_deg: 0.0, size: [1.4, 0.85]}
  - {name: big_shelf, center: [0.2, 2.0], yaw_deg: 90.0, size: [1.24, 0.40]}
  - {name: small_shelf, center: [3.0, 0.19], yaw_deg: 0.0, size: [0.74, 0.38]}
objects:     # poses are the centre of the object's base
  - {name: plate, id: 1, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.13}}
  - {name: plate, id: 2, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.13}}
  - {name: plate, id: 3, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.13}}
  - {name: plate, id: 4, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.13}}
  - {name: cup, id: 1, type: cup, height: 0.095, footprint: {shape: circle, radius: 0.04}}
  - {name: cup, id: 2, type: cup, height: 0.095, footprint: {shape: circle, radius: 0.04}}
  - {name: cup, id: 3, type: cup, height: 0.095, footprint: {shape: circle, radius: 0.04}}
  - {name: cup, id: 4, type: cup, height: 0.095, footprint: {shape: circle, radius: 0.04}}
  - {name: jug, id: 1, type: jug, height: 0.22, footprint: {shape: circle, radius: 0.07}}
  - {name: bowl, id: 1, type: bowl, height: 0.07, footprint: {shape: circle, radius: 0.09}}
