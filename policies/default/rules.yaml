# task rules this policy runs under instead of its training's (brachia ship --lost-support-s)
format: brachia-rules
version: 1
task:
  lost_support_s: 0.5
