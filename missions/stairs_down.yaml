# Up and down the same stairs: the paper's Rule "bend the legs to the downstairs direction"
# (§III) asks for backward_standing going up and forward_standing going down, with a switch
# on the landing. A mission cannot start on a platform (the course starts at level 0), so
# the robot climbs three steps of 0.15 m rise and 0.25 m run (31°, building stairs), crosses
# a 1.0 m landing, longer than its 0.72 m body, and goes down the same three steps.
schema_version: 1
name: stairs_down
terrain:
  - {type: flat, length: 1.0}
  - {type: stairs, steps: 3, rise: 0.15, run: 0.25}
  - {type: flat, length: 1.0}
  - {type: stairs, steps: 3, rise: -0.15, run: 0.25}
  - {type: flat, length: 1.0}
