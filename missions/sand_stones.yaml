# The paper's third task (Ye et al., §V-B, Fig. 19): a wooden case of sand and a wooden case
# of stones, both 1.5 m long and 7 cm high as in the paper. Feet sink 2 cm into the sand, so
# the walking gait with a raised swing crosses it; the 1.2 m of flat after it is room to
# switch to sprawling. The stones, up to 4 cm, are crossed by the crawling gait; seed 7 fixes
# their (to the robot unknown) layout for the checker and the simulator.
schema_version: 1
name: sand_stones
terrain:
  - {type: flat, length: 1.0}
  - {type: sand, length: 1.5, height: 0.07, sink: 0.02}
  - {type: flat, length: 1.2}
  - {type: stones, length: 1.5, height: 0.07, stone_size: 0.04, seed: 7}
  - {type: flat, length: 1.0}
