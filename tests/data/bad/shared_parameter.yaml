format: vantage-scenario/1
settings:
  relations:
    isNextTo:
      contact_tolerance: 0.05
    isOn:
      contact_tolerance: 0.02
