format: vantage-deployment/1
relations:
  isOn: {contact_tolerance: 0.02}
  reachable: {enabled: false}
  isLocatedAt: {trigger: periodic, period: 0.5}
rules:
  - {name: ownerSees, rule: "?o belongsTo ?a, ?o isVisible true -> ?a mayWant ?o"}
asserted_predicates: [belongsTo]
visibility: {kept_views_mib: 64}
beliefs: {mode: per_agent, gone_after: 3}
meshes: {formats: [stl, obj], max_vertices: 100000, import_in: child_process}
history: {keep_seconds: 60, keep_periods: 1000, keep_updates: 100, snapshot_every: 500}
