# The paper's figure 5 (Sisbot, Ros, Alami 2011, section V.A-D), with geometry of our own:
# Achile and Jido face to face across a table. A pink box; lifted, it reveals a grey box,
# a grey tape and an orange box on the grey box; the orange box is moved beside the others
# and the pink box seen again; then the pink box covers everything.
format: vantage-scenario/1
name: paper-fig5
self: JIDO
settings:
  relations:
    sees: {threshold: 0.5}
agents:
  - id: ACHILE
    kind: human
    pose: {xyz: [0.75, 0.0, 0.0], rpy: [0, 0, 180]}   # facing Jido across the table
    height: 1.75
    gaze: {target: [0.0, 0.0, 0.8]}                   # looking at the table
  - id: JIDO
    kind: robot
    urdf: robots/panda/panda_arm.urdf                 # its arm, on a pedestal at the table's edge
    pose: {xyz: [-0.7, -0.3, 0.75]}
    camera:                                           # stereo head above its body, looking down at the table
      link: panda_link0
      pose: {xyz: [-0.2, 0.3, 0.55], rpy: [0, 30, 0]}
      fov: [60, 45]
      foa: [50, 40]                                   # where both cameras overlap
    end_effectors: [panda_link8]
objects:
  - id: PEDESTAL
    color: [0.42, 0.43, 0.46]
    shape: {box: [0.3, 0.3, 0.75]}
    pose: {xyz: [-0.7, -0.3, 0.375]}
    movable: false
  - id: TABLE
    color: [0.62, 0.47, 0.33]
    shape: {box: [1.2, 0.8, 0.05]}
    pose: {xyz: [0.0, 0.0, 0.725]}                   # top at 0.75 m
    movable: false
  - id: PINK_BOX
    color: [0.96, 0.45, 0.71]                         # how viewers draw it (red, green, blue)
    shape: {box: [0.4, 0.4, 0.2]}
    pose: {xyz: [-0.04, 0.0, 0.85]}
steps:
  - at: 0.0
    label: "5.1"
    query:
      - {relation: reachable, agent: ACHILE, object: PINK_BOX}
      - {relation: reachable, agent: JIDO, object: PINK_BOX}
  - at: 2.0
    label: "5.2"                                      # Achile lifts the pink box away
    remove: [PINK_BOX]
    add:
      - {id: GREY_BOX, color: [0.6, 0.6, 0.62], shape: {box: [0.1, 0.1, 0.1]}, pose: {xyz: [0.0, -0.06, 0.8]}}
      - {id: GREY_TAPE, color: [0.45, 0.45, 0.47], shape: {cylinder: [0.045, 0.04]}, pose: {xyz: [0.0, 0.07, 0.77]}}
      - {id: ORANGE_BOX, color: [1.0, 0.55, 0.1], shape: {box: [0.06, 0.06, 0.06]}, pose: {xyz: [0.0, -0.06, 0.88]}}
    query:
      - {relation: reachable, agent: ACHILE, object: GREY_BOX}
      - {relation: reachable, agent: ACHILE, object: GREY_TAPE}
      - {relation: reachable, agent: ACHILE, object: ORANGE_BOX}
      - {relation: reachable, agent: JIDO, object: GREY_BOX}       # false+: the arm has no hand, and its flange cannot
                                                                   # get within 5 cm of the centre without touching the
                                                                   # orange box on top (the paper's Jido has a gripper)
      - {relation: reachable, agent: JIDO, object: GREY_TAPE}
      - {relation: reachable, agent: JIDO, object: ORANGE_BOX}
  - at: 4.0
    label: "5.3"                                      # the orange box beside the others; the pink box is back
    move: {ORANGE_BOX: {xyz: [0.1, 0.0, 0.78]}}
    add:
      - {id: PINK_BOX, color: [0.96, 0.45, 0.71], shape: {box: [0.4, 0.4, 0.2]}, pose: {xyz: [0.0, 0.32, 0.85]}}
  - at: 6.0
    label: "5.4"                                      # the pink box covers them all
    move: {PINK_BOX: {xyz: [-0.04, 0.0, 0.85]}}
    query:
      - {relation: reachable, agent: ACHILE, object: ORANGE_BOX}
      - {relation: reachable, agent: ACHILE, object: GREY_BOX}
      - {relation: reachable, agent: JIDO, object: ORANGE_BOX}
      - {relation: reachable, agent: JIDO, object: GREY_BOX}
