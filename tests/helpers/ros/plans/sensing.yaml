# Guards from topics (a Bool and a BatteryState expression), then an action long enough to
# collect engagement samples.
plan: sensing
steps:
  - wait: personHere
  - if: batteryLow
    then: [{action: fib, name: fib_low, params: {order: 2}}]
    else: [{action: fib, name: fib_high, params: {order: 2}}]
  - wait: engaged                 # the engagement topic is flowing
  - action: fib
    name: fib_engage
    params: {order: 40}
