format: vantage-scenario/1
settings:
  rules:
    - {name: above, rule: "?a isOn ?b, ?b isOn ?c -> ?a isAbove ?c"}
    - {name: lit, rule: "?a isOn ?b -> ?a isVisible true"}
