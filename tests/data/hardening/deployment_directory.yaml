# The deployment is a directory: once a bare "Is a directory" with no place.
format: vantage-scenario/1
deployment: .
agents:
  - {id: A, kind: human, pose: {xyz: [0, 0, 0]}}
