format: vantage-scenario/1
agents:
  - id: BOB
    kind: human
    pose: {xyz: [0, 0, 0]}
    gaze: {target: MUG}
