format: vantage-scenario/1
settings:
  relations:
    isOn:
      ? [trigger, period]
      : on_change
