format: vantage-scenario/1
settings:
  relations:
    sees: {threshold: 0.5}
    isOn: {period: 0.5}
