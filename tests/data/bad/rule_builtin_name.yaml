format: vantage-scenario/1
settings:
  rules:
    - {name: contains, rule: "?a isOn ?b -> ?b holds ?a"}
