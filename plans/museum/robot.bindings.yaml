# The museum actions of Table I on the robot, through the ROS 2 bridge (docs/ros.md):
#   pnpy ros run plans/museum/tour.yaml#death --bindings plans/museum/robot.bindings.yaml \
#       --store tours.sqlite --policy ucbvi
# Navigation is Nav2; speech goes to a text-to-speech node's topic; the touchscreen reports the
# stop button and "tell me more"; a person tracker says when the visitors walked away; the
# LCAS engagement detector publishes the engagement. Check it on the robot first:
#   pnpy ros check plans/museum/robot.bindings.yaml plans/museum/tour.yaml#death
# (nav2_msgs must be importable: source the robot's ROS 2 setup). The simulated twin of these
# actions is sim.bindings.yaml.
timeout: 900
ros:
  server_timeout: 10
  actions:
    gotoExhibit_*:                          # drive to the exhibit (poses of the death tour)
      type: nav2_msgs/action/NavigateToPose
      name: navigate_to_pose
      goal:
        pose.header.frame_id: map
        pose.pose.position.x: $exhibit.x
        pose.pose.position.y: $exhibit.y
        pose.pose.orientation.w: 1.0
      tables:
        exhibit:
          "1": {x: 5.0, y: 11.5}
          "2": {x: 12.0, y: 2.0}
          "3": {x: 26.0, y: 11.0}
          "4": {x: 9.0, y: 10.5}
          "5": {x: 20.0, y: 3.0}
          "6": {x: 29.0, y: 6.0}
      result_timeout: 240
    describeTour:                           # speech: the TTS node reads this topic
      type: std_msgs/msg/String
      name: /speech/say
      message: {data: "Welcome to our tour! Please follow me."}
      hold: 45.0
    describeExhibit:
      type: std_msgs/msg/String
      name: /speech/say
      message: {data: "describe the exhibit"}
      hold: 60.0
    describeMoreExhibit:
      type: std_msgs/msg/String
      name: /speech/say
      message: {data: "tell more about the exhibit"}
      hold: 50.0
    endTour:
      type: std_msgs/msg/String
      name: /speech/say
      message: {data: "That was the end of our tour, thank you for coming!"}
      hold: 8.0
    doNothing:
      type: std_msgs/msg/String
      name: /touchscreen/page
      message: {data: idle}
      hold: 5.0
  conditions:
    stopPressed: /touchscreen/stop_pressed      # std_msgs/Bool
    visitorAsked: /touchscreen/more_pressed     # std_msgs/Bool
    visitorLeft: /people_tracker/nobody_here    # std_msgs/Bool
  events: pnp/conditionEvent
  engagement: /engagement_detector/value        # std_msgs/Float32
