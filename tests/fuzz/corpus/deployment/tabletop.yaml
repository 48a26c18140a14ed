# A deployment for tabletop interaction: every location relation on, with their defaults
# written out, and one rule of our own on top of the built-in ones.
format: vantage-deployment/1
plugins:
  policy: lenient          # a broken plugin is reported, the others run
relations:
  isOn: {contact_tolerance: 0.03}
  isIn: {containment_tolerance: 0.01}
  isNextTo: {reach_factor: 0.5}
  isLocatedAt: {sectors: 4, near_distance: 1.0}
rules:
  - {name: isAbove, rule: "?a isOn ?b, ?b isOn ?c -> ?a isAbove ?c"}
