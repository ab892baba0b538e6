# A second layout that no default model trains on: a 4.5 x 3.5 m room, a longer and higher
# table turned by 90 degrees, a three-level big shelf against the y = 3.5 wall and a small
# shelf against the x = 4.5 wall. Used to measure generalisation to a new environment.
name: second_room
room: {size_x: 4.5, size_y: 3.5}
surfaces:
  - {name: table, kind: table, center: [2.2, 1.6], yaw_deg: 90.0, height: 0.76, size: [1.6, 0.9],
     seats: [[1.55, 1.2], [1.55, 2.0], [2.85, 1.2], [2.85, 2.0]]}
  - {name: big_shelf_1, kind: shelf, center: [2.0, 3.32], yaw_deg: 180.0, height: 0.50, size: [1.4, 0.32]}
  - {name: big_shelf_2, kind: shelf, center: [2.0, 3.32], yaw_deg: 180.0, height: 0.90, size: [1.4, 0.32]}
  - {name: big_shelf_3, kind: shelf, center: [2.0, 3.32], yaw_deg: 180.0, height: 1.30, size: [1.4, 0.32]}
  - {name: small_shelf_1, kind: shelf, center: [4.32, 1.0], yaw_deg: 90.0, height: 0.35, size: [0.8, 0.32]}
  - {name: small_shelf_2, kind: shelf, center: [4.32, 1.0], yaw_deg: 90.0, height: 0.70, size: [0.8, 0.32]}
obstacles:
  - {name: table, center: [2.2, 1.6], yaw_deg: 90.0, size: [1.6, 0.9]}
  - {name: big_shelf, center: [2.0, 3.32], yaw_deg: 180.0, size: [1.44, 0.36]}
  - {name: small_shelf, center: [4.32, 1.0], yaw_deg: 90.0, size: [0.84, 0.36]}
objects:
  - {name: plate, id: 1, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.135}}
  - {name: plate, id: 2, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.135}}
  - {name: plate, id: 3, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.135}}
  - {name: plate, id: 4, type: plate, height: 0.02, footprint: {shape: circle, radius: 0.135}}
  - {name: cup, id: 1, type: cup, height: 0.10, footprint: {shape: circle, radius: 0.042}}
  - {name: cup, id: 2, type: cup, height: 0.10, footprint: {shape: circle, radius: 0.042}}
  - {name: cup, id: 3, type: cup, height: 0.10, footprint: {shape: circle, radius: 0.042}}
  - {name: cup, id: 4, type: cup, height: 0.10, footprint: {shape: circle, radius: 0.042}}
  - {name: jug, id: 1, type: jug, height: 0.24, footprint: {shape: circle, radius: 0.075}}
  - {name: bowl, id: 1, type: bowl, height: 0.075, footprint: {shape: circle, radius: 0.095}}
