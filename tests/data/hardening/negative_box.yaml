# A box of negative size.
format: vantage-scenario/1
agents:
  - {id: A, kind: human, pose: {xyz: [0, 0, 0]}}
objects:
  - {id: BOX, shape: {box: [0.2, -0.2, 0.2]}, pose: {xyz: [1, 0, 0.8]}}
