format: vantage-scenario/1
name: prior-knowledge
settings:
  rules:
    - {name: ownerSees, rule: "?o belongsTo ?a, ?o isVisible true -> ?a mayWant ?o"}
import:
  - {file: prior.nq}
  - {file: achile.ttl, model: ACHILE}
agents:
  - {id: ACHILE, kind: human, pose: {xyz: [1.1, 0, 0], rpy: [0, 0, 180]}}
  - {id: JIDO, kind: robot, pose: {xyz: [-1.0, 0, 0]}, camera: {pose: {xyz: [0, 0, 1.3], rpy: [0, 25, 0]}}}
objects:
  - {id: TABLE, shape: {box: [1.2, 0.8, 0.05]}, pose: {xyz: [0, 0, 0.725]}, movable: false}
  - {id: CUP, shape: {cylinder: [0.04, 0.1]}, pose: {xyz: [0.1, 0, 0.8]}}
  - {id: BOOK, shape: {box: [0.2, 0.15, 0.04]}, pose: {xyz: [-0.2, 0.2, 0.77]}}
steps:
  - {at: 0, label: start}
