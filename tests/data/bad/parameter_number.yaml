format: vantage-scenario/1
settings:
  relations:
    isLocatedAt:
      near_distance: far
