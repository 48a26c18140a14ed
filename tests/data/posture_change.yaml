format: vantage-scenario/1
name: posture-change
agents:
  - id: BOB
    kind: human
    pose: {xyz: [1.0, 0.0, 0.0], rpy: [0, 0, 180]}
  - id: JIDO
    kind: robot
    pose: {xyz: [-1.0, 0.0, 0.0]}
    camera: {pose: {xyz: [0, 0, 1.3], rpy: [0, 20, 0]}}
objects:
  - id: TABLE
    shape: {box: [1.2, 0.8, 0.05]}
    pose: {xyz: [0.0, 0.0, 0.725]}
    movable: false
  - id: MUG
    shape: {cylinder: [0.04, 0.1]}
    pose: {xyz: [0.3, 0.0, 0.8]}
steps:
  - at: 0
    label: standing
    query:
      - {relation: reachable, agent: BOB, object: MUG}
  - at: 1
    label: sits
    agents: {BOB: {posture: sitting}}
