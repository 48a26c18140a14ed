format: vantage-scenario/1
agents:
  - id: ACHILE
    kind: human
    pose: {xyz: [.nan, 0, 0]}
