# An aborted goal that nothing handles: the plan ends with outcome `failed` (no hang).
plan: unhandled
steps:
  - fibAbort
  - screenOn
