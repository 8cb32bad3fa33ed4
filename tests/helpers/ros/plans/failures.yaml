# Every way a ROS-backed action can fail, each caught by on_fail so the plan reaches its goal.
plan: failures
steps:
  - action: fibAbort
    on_fail: []
  - action: fibReject
    on_fail: []
  - action: fibHang
    timeout: 2
    on_fail: []
  - action: screenOff
    on_fail: []
  - action: screenOn
  - action: show
    params: {text: hello}
  - action: fib
    params: {order: 5}
  - if: longFib
    then: [{goal: long}]
    else: [{fail: short}]
