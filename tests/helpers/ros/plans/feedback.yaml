# A guard on a goal's feedback: the plan moves on as soon as the feedback says enough, and the
# goal, still running, is ended (its goal cancelled at the server).
plan: feedback
outcomes: {goal: [enough], fail: [early]}
steps:
  - sense: fibWatch
    if: fibWatch.feedback.sequence.5>3
    then: [{goal: enough}]
    else: [{fail: early}]
