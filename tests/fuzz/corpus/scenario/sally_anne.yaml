# The Sally-Anne test (Baron-Cohen et al., 1985): Sally sees the marble put in the basket
# and goes out behind the wall; Anne moves the marble into the box; Sally comes back. Where
# will Sally look for it? With per-agent beliefs (the default), Sally's model still says the
# marble isIn the basket; Anne's and the robot's say the box. When Sally looks into the open
# basket and the marble is not there, her belief of its place goes; told, she knows.
#
#   vantage run examples/sally_anne.yaml
#   vantage divergences examples/sally_anne.yaml --at sally_returns
format: vantage-scenario/1
name: sally_anne
self: JIDO
settings:
  beliefs:
    mode: per_agent
    perception: sees        # an agent perceives an object it sees ...
    seen_ratio: 0.5         # ... more than half of
    gone_after: 3           # updates of an empty believed place before the belief goes
    absence_seen_in: attention   # noticed where one looks, not in the corner of the eye
agents:
  - id: SALLY
    kind: human
    pose: {xyz: [-0.5, -1.0, 0.0], rpy: [0, 0, 90]}     # facing the table (+y)
  - id: ANNE
    kind: human
    pose: {xyz: [0.6, -0.6, 0.0], rpy: [0, 0, 90]}
  - id: JIDO
    kind: robot
    pose: {xyz: [0.0, 1.3, 0.0], rpy: [0, 0, -90]}      # watching from across the table
    camera:
      pose: {xyz: [0.0, 0.0, 1.5], rpy: [0, 30, 0]}
      fov: [90, 60]
objects:
  - id: TABLE
    shape: {box: [2.0, 0.8, 0.05]}
    pose: {xyz: [0.0, 0.0, 0.725]}                      # top at 0.75 m
    movable: false
  - id: WALL                                            # the room's door side
    shape: {box: [0.1, 3.0, 2.2]}
    pose: {xyz: [-2.0, -0.5, 1.1]}
    movable: false
  - id: BASKET                                          # open: one sees into it from above
    shape: {mesh: meshes/bowl.obj, scale: 1.5}
    pose: {xyz: [-0.5, 0.0, 0.8025]}
  - id: BOX                                             # open, with walls that hide its floor from afar
    shape: {mesh: meshes/open_box.obj}
    pose: {xyz: [0.6, 0.0, 0.85]}
  - id: MARBLE
    shape: {sphere: 0.025}
    pose: {xyz: [-0.5, 0.0, 0.777]}                     # on the basket's floor
steps:
  - at: 0.0
    label: start                                        # everyone sees the marble in the basket
    agents:
      SALLY: {gaze: {target: BASKET}}
      ANNE: {gaze: {target: BASKET}}
  - at: 1.0
    label: sally_leaves                                 # behind the wall, facing away
    move: {SALLY: {xyz: [-3.0, -1.0, 0.0], rpy: [0, 0, 180]}}
    agents:
      SALLY: {gaze: null}
  - at: 2.0
    label: anne_takes                                   # the marble in Anne's hand
    move: {MARBLE: {xyz: [0.1, -0.3, 1.1]}}
    agents:
      ANNE: {gaze: {target: MARBLE}}
  - at: 3.0
    label: anne_hides                                   # into the box
    move: {MARBLE: {xyz: [0.6, 0.0, 0.777]}}
  - at: 4.0
    label: sally_returns                                # back at the table, talking to Anne
    move: {SALLY: {xyz: [-0.5, -1.0, 0.0], rpy: [0, 0, 90]}}
    agents:
      SALLY: {gaze: {target: ANNE}}
  - at: 5.0
    label: sally_looks                                  # into the basket: the marble is not there
    agents:
      SALLY: {gaze: {target: BASKET}}
  - at: 6.0
    label: sally_looks_again
  - at: 7.0
    label: sally_sees_it_gone                           # third update with the place empty
  - at: 8.0
    label: anne_tells                                   # "I put it in the box"
    inform: {SALLY: [MARBLE]}
