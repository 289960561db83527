# A long course with every segment type, 11.5 m: what the paper's three tasks do one by one,
# in one run. A 0.12 m doorsill (stepped over, §V-A); three 0.12 m steps on 0.28 m runs up
# to a 1.0 m platform and a 14.4° slope (0.36 m over 1.4 m) back down to level 0; a 0.15 m
# gap; then the wooden cases of §V-B, a little lower than the paper's (6 cm of sand, 6 cm
# with 4 cm stones). Flats of 0.8 m or more between the obstacles leave room for the
# configuration switches.
schema_version: 1
name: course
rate_hz: 100
start: {x: 0.0, configuration: backward_standing}
limits: {stability_margin: 0.03}
terrain:
  - {type: flat, length: 1.0}
  - {type: doorsill, height: 0.12, depth: 0.20}
  - {type: flat, length: 0.8}
  - {type: stairs, steps: 3, rise: 0.12, run: 0.28}
  - {type: flat, length: 1.0}
  - {type: slope, length: 1.4, rise: -0.36}
  - {type: flat, length: 0.8}
  - {type: gap, width: 0.15}
  - {type: flat, length: 0.9}
  - {type: sand, length: 1.2, height: 0.06, sink: 0.02}
  - {type: flat, length: 1.0}
  - {type: stones, length: 1.2, height: 0.06, stone_size: 0.04, seed: 3}
  - {type: flat, length: 1.0}
