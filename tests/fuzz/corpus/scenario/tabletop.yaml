# Achile (a human) and Jido (a robot) face to face across a table. Objects are stacked,
# put in a crate, separated and moved around them.
format: vantage-scenario/1
name: tabletop
self: JIDO
deployment: deploy/tabletop.yaml
agents:
  - id: ACHILE
    kind: human
    pose: {xyz: [0.9, 0.0, 0.0], rpy: [0, 0, 180]}   # facing -x, towards the table
    height: 1.75
  - id: JIDO
    kind: robot
    pose: {xyz: [-0.9, 0.0, 0.0]}                   # facing +x
    camera:
      pose: {xyz: [0.0, 0.0, 1.3], rpy: [0, 25, 0]}
      fov: [60, 45]
      foa: [30, 30]
objects:
  - id: TABLE
    shape: {box: [1.2, 0.8, 0.05]}
    pose: {xyz: [0.0, 0.0, 0.725]}                 # top at 0.75 m
    movable: false
  - id: BOOK
    shape: {box: [0.2, 0.15, 0.04]}
    pose: {xyz: [0.15, -0.2, 0.77]}
  - id: CUP
    shape: {cylinder: [0.04, 0.1]}
    pose: {xyz: [0.3, 0.25, 0.8]}
  - id: CRATE
    shape: {box: [0.3, 0.3, 0.2]}
    pose: {xyz: [-0.35, 0.1, 0.85]}
  - id: BOWL
    shape: {mesh: meshes/bowl.obj}
    pose: {xyz: [-0.4, -0.25, 0.785]}
steps:
  - at: 0.0
    label: initial
  - at: 1.0
    label: stack                                    # the cup goes onto the book
    move: {CUP: {xyz: [0.15, -0.2, 0.84]}}
  - at: 2.0
    label: contain                                  # a toy appears in the crate
    add:
      - {id: TOY, shape: {sphere: 0.04}, pose: {xyz: [-0.35, 0.1, 0.83]}}   # on the crate floor
  - at: 3.0
    label: separate                                 # the cup comes back beside the book
    move: {CUP: {xyz: [0.15, 0.0, 0.8]}}
  - at: 4.0
    label: move                                     # the book slides to Jido's side, rotated
    move: {BOOK: {xyz: [-0.45, -0.3, 0.77], rpy: [0, 0, 30]}}
  - at: 5.0
    label: take                                     # the toy is taken out of sight
    remove: [TOY]
