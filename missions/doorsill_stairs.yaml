# The paper's first task (Ye et al., §V-A, Figs. 14-15): a doorsill followed by steep stairs.
# The doorsill, 0.15 m high and 0.20 m deep, is a quarter of the 0.6 m leg span: the robot
# steps onto it and off it and switches configuration twice to keep its shanks off it
# (backward → outward when the front feet are on it, outward → forward when the hind feet
# are). The 1.3 m flat after it is the 0.6 m between front and hind feet plus a thigh's
# length (0.3 m) of knee overhang on either side, so the whole robot is clear of the sill and
# still clear of the first riser when it switches back to backward_standing for the stairs,
# as in Fig. 15 (a shorter flat makes the hind legs switch later, through inward_standing).
# The four
# stairs, 0.15 m rise on a 0.20 m run, climb at atan(0.15/0.20) = 36.9°, steeper than the
# 30-35° of building stairs; the 1.2 m landing holds the whole robot at the top.
schema_version: 1
name: doorsill_stairs
start: {x: 0.0, configuration: backward_standing}
terrain:
  - {type: flat, length: 1.0}
  - {type: doorsill, height: 0.15, depth: 0.20}
  - {type: flat, length: 1.3}
  - {type: stairs, steps: 4, rise: 0.15, run: 0.20}
  - {type: flat, length: 1.2}
