# A 0.20 m gap, a third of the 0.6 m leg span: the walking gait (paper §IV-A, gap crossing
# as in its ref. [15]) steps across it one foot at a time. 1.0 m of flat before it is room
# to walk up to it; 1.2 m after it holds the whole robot, so the goal is reached with all
# four feet past the gap.
schema_version: 1
name: gap
terrain:
  - {type: flat, length: 1.0}
  - {type: gap, width: 0.20}
  - {type: flat, length: 1.2}
