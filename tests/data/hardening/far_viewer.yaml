# A viewer 1e18 m away: finite, and once accepted, it aborted inside Embree.
format: vantage-scenario/1
agents:
  - {id: FAR, kind: human, pose: {xyz: [1.0e18, 0, 0]}}
objects:
  - {id: BOX, shape: {box: [0.2, 0.2, 0.2]}, pose: {xyz: [1, 0, 0.8]}}
