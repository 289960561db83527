"""quadc — an offline motion compiler for the THU-QUAD II quadruped.

A YAML mission describes the course; quadc picks leg configurations and static gaits by the
rules of Ye et al., "Multi-task Control for a Quadruped Robot with Changeable Leg
Configuration" (the paper), solves the leg inverse kinematics, times the motion under the joint
limits, checks it and writes time-stamped joint-angle tables (CSV, MCAP).

Naming convention used throughout the code:

* A position is named ``<point>_in_<frame>``: ``foot_in_base``, ``foot_in_world``,
  ``com_in_world``. A rigid transform is ``transform_<from>_to_<to>``. Frames are ``world``
  (x forward along the course, y left, z up; REP-103), ``base`` (the body centre, x forward)
  and ``hip`` (a leg's HAA joint, axes parallel to ``base``).
* Quantities carry their unit when it is not obvious: ``margin_m``, ``angle_deg``,
  ``torque_nm``; everything without a suffix is SI (m, s, rad, N, Nm).
* Arrays of joint values are always in the canonical order of :data:`quadc.robot.JOINT_NAMES`
  (LF, RF, LH, RH; HAA, HFE, KFE), never in a tool's internal order.
* Quaternions are stored x, y, z, w (ROS and Pinocchio order).
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
