# The paper's second task (Ye et al., §V-A, Fig. 16, tested on the robot in Fig. 18): two
# steps up, a platform, and a slope down. The steps rise 0.12 m on 0.30 m runs (a tread
# holds a whole foot); the 1.0 m platform lets the robot switch from backward_standing
# (upstairs) to forward_standing (downhill) without a U-turn. The slope falls the 0.24 m of
# the two steps over 1.0 m, atan(0.24) = 13.5°, back to the start level.
schema_version: 1
name: stairs_slope
terrain:
  - {type: flat, length: 0.8}
  - {type: stairs, steps: 2, rise: 0.12, run: 0.30}
  - {type: flat, length: 1.0}
  - {type: slope, length: 1.0, rise: -0.24}
  - {type: flat, length: 1.0}
