# A 2 m wide corridor around a 20 m x 12 m block (outer walls x 0..24, y 0..16 m). The
# walls are symmetric under a half turn about (12, 8): the south and north sides look alike
# (a door and two alcoves each), as do the west and east sides (one alcove each). A single
# cabinet breaks the symmetry: it stands against the inner block at x 3.5..5 m, next to the
# robot's start and in view from it, so global localisation from the start is well posed
# (one look tells the truth from its twin); from anywhere the cabinet is out of sight, the
# place and its half-turn twin look alike until the robot has seen it. (Until scanbench 2026-12-13 the cabinet stood on the east side, at (23.7, 4.0),
# out of sight for the first 40 s of the route: global localisation from the start was
# ambiguous between the truth and its twin, and no localiser can pick the right one better
# than by chance; benchmarks/localization_worlds.py still measures that layout.)
version: 1
purpose: Circuit with look-alike parts and one distinguishing cabinet, for global localisation.

materials:
  default: 0.8

walls:
  # west half of the outer wall, from the south door round to the north door
  - type: polyline
    points: [[11.4, 0.0], [6.5, 0.0], [6.5, -0.6], [5.0, -0.6], [5.0, 0.0], [0.0, 0.0],
             [0.0, 7.25], [-0.6, 7.25], [-0.6, 8.75], [0.0, 8.75], [0.0, 16.0],
             [5.0, 16.0], [5.0, 16.6], [6.5, 16.6], [6.5, 16.0], [11.4, 16.0]]
  # east half, from the north door round to the south door
  - type: polyline
    points: [[12.6, 16.0], [17.5, 16.0], [17.5, 16.6], [19.0, 16.6], [19.0, 16.0],
             [24.0, 16.0], [24.0, 8.75], [24.6, 8.75], [24.6, 7.25], [24.0, 7.25],
             [24.0, 0.0], [19.0, 0.0], [19.0, -0.6], [17.5, -0.6], [17.5, 0.0], [12.6, 0.0]]
  # the inner block
  - {type: rectangle, center: [12.0, 8.0], size: [20.0, 12.0]}

obstacles:
  # the one distinguishing cabinet, against the inner block's south face next to the start
  # (its half-turn twin place, x 19..20.5 on the block's north face, is bare wall)
  - {type: box, center: [4.25, 1.775], size: [1.5, 0.45]}

regions:
  south_entry: {kind: entrance, type: rectangle, center: [11.7, -1.0], size: [0.4, 0.8]}
  south_exit: {kind: exit, type: rectangle, center: [12.3, -1.0], size: [0.4, 0.8]}
  north_entry: {kind: entrance, type: rectangle, center: [12.3, 17.0], size: [0.4, 0.8]}
  north_exit: {kind: exit, type: rectangle, center: [11.7, 17.0], size: [0.4, 0.8]}
  start_area: {kind: spawn, type: rectangle, center: [3.0, 1.0], size: [0.8, 0.8]}
  east_alcove: {kind: goal, type: rectangle, center: [23.0, 8.0], size: [1.0, 1.0]}

robot:
  start: {x: 3.0, y: 1.0, theta_deg: 0.0}
  footprint_radius: 0.3
  route: [[23.0, 1.0], [23.0, 15.0], [1.0, 15.0], [1.0, 1.0]]    # counter-clockwise laps
  loop: true

sensor_mount: {x: 0.2, y: 0.0, theta_deg: 0.0}

route_graph:
  clearance: 0.25
  nodes:
    S_in: {position: [11.7, -1.0], kind: entrance, region: south_entry}
    S_out: {position: [12.3, -1.0], kind: exit, region: south_exit}
    N_in: {position: [12.3, 17.0], kind: entrance, region: north_entry}
    N_out: {position: [11.7, 17.0], kind: exit, region: north_exit}
    s_door: {position: [12.0, 1.0], kind: junction}
    n_door: {position: [12.0, 15.0], kind: junction}
    sw: {position: [1.0, 1.0], kind: waypoint}
    se: {position: [23.0, 1.0], kind: waypoint}
    ne: {position: [23.0, 15.0], kind: waypoint}
    nw: {position: [1.0, 15.0], kind: waypoint}
  edges:
    - [S_in, s_door]
    - [s_door, S_out]
    - [N_in, n_door]
    - [n_door, N_out]
    # round the ring, both ways
    - [s_door, se]
    - [se, s_door]
    - [se, ne]
    - [ne, se]
    - [ne, n_door]
    - [n_door, ne]
    - [n_door, nw]
    - [nw, n_door]
    - [nw, sw]
    - [sw, nw]
    - [sw, s_door]
    - [s_door, sw]
  branch:
    s_door: {S_out: 0.2, se: 0.4, sw: 0.4}
    n_door: {N_out: 0.2, ne: 0.4, nw: 0.4}
