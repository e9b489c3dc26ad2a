# A 20 m x 15 m entrance hall (x 0..20, y 0..15 m) with a glass facade and 3 m main entrance
# to the south, doors to the west, the east and two to the north, four pillars, a kiosk,
# benches and a reception desk. The robot start is a stationary sensor at shin height on the
# north-east face of the south-west pillar, looking north-east over the lobby (its 270 degree
# field of view leaves only the empty south-west corner behind it: from there about 97 % of
# the people in the hall are within 17 m, half of them within 5.5 m, where a 0.33 degree laser
# puts at least two beams on a leg; from the north-west corner most people were 9-17 m away
# with one beam per leg); the robot route is a patrol for moving-sensor runs.
version: 1
purpose: Open lobby with pillars and five entrances, watched by a stationary sensor.

materials:
  default: 0.8      # painted walls, concrete pillars
  glass: 0.1        # south facade
  metal: 0.95       # kiosk
  fabric: 0.3       # upholstered benches

walls:
  - {type: segment, from: [0.0, 0.0], to: [8.5, 0.0], material: glass}
  - {type: segment, from: [11.5, 0.0], to: [20.0, 0.0], material: glass}
  - {type: segment, from: [20.0, 0.0], to: [20.0, 9.0]}                      # east door 9..10.5
  - {type: polyline, points: [[20.0, 10.5], [20.0, 15.0], [16.0, 15.0]]}     # north doors
  - {type: segment, from: [14.5, 15.0], to: [5.5, 15.0]}                     # 14.5..16, 4..5.5
  - {type: polyline, points: [[4.0, 15.0], [0.0, 15.0], [0.0, 8.0]]}         # west door 6.5..8
  - {type: segment, from: [0.0, 6.5], to: [0.0, 0.0]}

obstacles:
  - {type: circle, center: [6.0, 4.5], radius: 0.3}        # pillars
  - {type: circle, center: [14.0, 4.5], radius: 0.3}
  - {type: circle, center: [6.0, 10.5], radius: 0.3}
  - {type: circle, center: [14.0, 10.5], radius: 0.3}
  - {type: box, center: [12.0, 6.0], size: [0.8, 0.8], theta_deg: 45.0, material: metal}
  - {type: box, center: [2.0, 11.5], size: [0.5, 2.0], material: fabric}
  - {type: box, center: [18.0, 4.0], size: [0.5, 2.0], material: fabric}
  - {type: box, center: [10.0, 13.6], size: [3.0, 0.8]}    # reception desk

regions:
  # entering and leaving some 5-8 m outside each door, where the walls hide people from the
  # stationary sensor (the north-west door's regions lie to its sides: the sensor looks
  # straight out through it), so that people walk into view through the doors and out of
  # it instead of appearing and vanishing in plain view
  south_entry: {kind: entrance, type: rectangle, center: [9.5, -7.5], size: [1.0, 1.2]}
  south_exit: {kind: exit, type: rectangle, center: [10.5, -7.5], size: [1.0, 1.2]}
  west_entry: {kind: entrance, type: rectangle, center: [-7.0, 7.0], size: [1.2, 0.5]}
  west_exit: {kind: exit, type: rectangle, center: [-7.0, 7.5], size: [1.2, 0.5]}
  east_entry: {kind: entrance, type: rectangle, center: [26.0, 10.0], size: [1.2, 0.5]}
  east_exit: {kind: exit, type: rectangle, center: [26.0, 9.5], size: [1.2, 0.5]}
  north1_entry: {kind: entrance, type: rectangle, center: [1.0, 21.0], size: [1.2, 0.5]}
  north1_exit: {kind: exit, type: rectangle, center: [8.5, 21.0], size: [1.2, 0.5]}
  north2_entry: {kind: entrance, type: rectangle, center: [15.0, 21.0], size: [0.5, 1.2]}
  north2_exit: {kind: exit, type: rectangle, center: [15.5, 21.0], size: [0.5, 1.2]}
  lobby: {kind: spawn, type: rectangle, center: [10.0, 9.2], size: [2.0, 1.2]}
  reception: {kind: goal, type: rectangle, center: [10.0, 12.6], size: [1.2, 0.4]}

robot:
  start: {x: 6.45, y: 4.95, theta_deg: 45.0}    # the stationary sensor, at the SW pillar
  footprint_radius: 0.3
  route: [[3.0, 12.5], [17.0, 12.5], [17.0, 2.5], [3.0, 2.5]]
  loop: true

sensor_mount: {x: 0.0, y: 0.0, theta: 0.0}

route_graph:
  clearance: 0.3
  nodes:
    S_in: {position: [9.5, -7.5], kind: entrance, region: south_entry}
    S_out: {position: [10.5, -7.5], kind: exit, region: south_exit}
    W_in: {position: [-7.0, 7.0], kind: entrance, region: west_entry}
    W_out: {position: [-7.0, 7.5], kind: exit, region: west_exit}
    E_in: {position: [26.0, 10.0], kind: entrance, region: east_entry}
    E_out: {position: [26.0, 9.5], kind: exit, region: east_exit}
    N1_in: {position: [1.0, 21.0], kind: entrance, region: north1_entry}
    N1_out: {position: [8.5, 21.0], kind: exit, region: north1_exit}
    N2_in: {position: [15.0, 21.0], kind: entrance, region: north2_entry}
    N2_out: {position: [15.5, 21.0], kind: exit, region: north2_exit}
    # just outside each door (and 6 m out from the north-west door, in line with it)
    s_in_o: {position: [9.5, -1.2], kind: waypoint}
    s_out_o: {position: [10.5, -1.2], kind: waypoint}
    w_in_o: {position: [-1.2, 7.0], kind: waypoint}
    w_out_o: {position: [-1.2, 7.5], kind: waypoint}
    e_in_o: {position: [21.2, 10.0], kind: waypoint}
    e_out_o: {position: [21.2, 9.5], kind: waypoint}
    n1_in_f: {position: [4.5, 21.0], kind: waypoint}
    n1_out_f: {position: [5.0, 21.0], kind: waypoint}
    n1_in_o: {position: [4.5, 16.2], kind: waypoint}
    n1_out_o: {position: [5.0, 16.2], kind: waypoint}
    n2_in_o: {position: [15.0, 16.2], kind: waypoint}
    n2_out_o: {position: [15.5, 16.2], kind: waypoint}
    # just inside each door
    s_in: {position: [9.5, 1.5], kind: waypoint}
    s_out: {position: [10.5, 1.5], kind: waypoint}
    w_in: {position: [1.5, 7.0], kind: waypoint}
    w_out: {position: [1.5, 7.5], kind: waypoint}
    e_in: {position: [18.5, 10.0], kind: waypoint}
    e_out: {position: [18.5, 9.5], kind: waypoint}
    n1_in: {position: [4.5, 13.5], kind: waypoint}
    n1_out: {position: [5.0, 13.5], kind: waypoint}
    n2_in: {position: [15.0, 13.5], kind: waypoint}
    n2_out: {position: [15.5, 13.5], kind: waypoint}
    hub: {position: [10.0, 7.5], kind: junction}
    desk: {position: [10.0, 12.6], kind: waypoint}
  edges:
    - [S_in, s_in_o]
    - [s_in_o, s_in]
    - [s_in, hub]
    - [hub, s_out]
    - [s_out, s_out_o]
    - [s_out_o, S_out]
    - [W_in, w_in_o]
    - [w_in_o, w_in]
    - [w_in, hub]
    - [hub, w_out]
    - [w_out, w_out_o]
    - [w_out_o, W_out]
    - [E_in, e_in_o]
    - [e_in_o, e_in]
    - [e_in, hub]
    - [hub, e_out]
    - [e_out, e_out_o]
    - [e_out_o, E_out]
    - [N1_in, n1_in_f]
    - [n1_in_f, n1_in_o]
    - [n1_in_o, n1_in]
    - [n1_in, hub]
    - [hub, n1_out]
    - [n1_out, n1_out_o]
    - [n1_out_o, n1_out_f]
    - [n1_out_f, N1_out]
    - [N2_in, n2_in_o]
    - [n2_in_o, n2_in]
    - [n2_in, hub]
    - [hub, n2_out]
    - [n2_out, n2_out_o]
    - [n2_out_o, N2_out]
    - [hub, desk]
    - [desk, hub]
  branch:
    hub: {s_out: 0.35, w_out: 0.15, e_out: 0.15, n1_out: 0.1, n2_out: 0.1, desk: 0.15}
