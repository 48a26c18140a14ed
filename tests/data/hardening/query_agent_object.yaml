# A query whose object is an agent: once an error with no file or line.
format: vantage-scenario/1
agents:
  - {id: A, kind: human, pose: {xyz: [0, 0, 0]}}
  - {id: B, kind: human, pose: {xyz: [1, 0, 0]}}
steps:
  - at: 0
    query:
      - {relation: reachable, agent: A, object: B}
