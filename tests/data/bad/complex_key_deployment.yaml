format: vantage-deployment/1
? - {name: isAbove, rule: "?a isOn ?b -> ?a isAbove ?b"}
: true
