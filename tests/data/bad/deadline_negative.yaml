format: vantage-scenario/1
settings:
  relations:
    sees:
      deadline: -2
