# A ramp up and down: 15° over 1.2 m each way (0.32 m of rise), inside the 21° that
# friction 0.6 allows (atan 0.6 = 31° less a 10° margin). The climbing gait keeps the body
# parallel to the slope by Rule 1 (paper §IV-B); the 1.0 m top is room to switch from
# backward_standing (uphill) to forward_standing (downhill).
schema_version: 1
name: slopes
terrain:
  - {type: flat, length: 1.0}
  - {type: slope, length: 1.2, angle_deg: 15}
  - {type: flat, length: 1.0}
  - {type: slope, length: 1.2, angle_deg: -15}
  - {type: flat, length: 1.0}
