format: vantage-scenario/1
settings:
  relations:
    isOn:
      isolation: thread
