format: vantage-scenario/1
agents:
  - id: JIDO
    kind: robot
    pose: {xyz: [0, 0, 0]}
    camera:
      fov: [270, 45]
