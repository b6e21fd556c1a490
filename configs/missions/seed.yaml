# The report's 5-waypoint mission (shared/seed MISSION.md). Waypoint 3 = 4 (a 3 s wait),
# waypoint 5 = 1 (return, arriving at 0.76 m/s). Frame: base_link (x forward, z up), SI units.
name: seed
description: "Report mission: reach out right, sweep back, wait 3 s, return fast"
waypoints:
  - [0.25, -0.03, 0.25]
  - [0.09, -0.34, 0.05]
  - [-0.12, -0.31, 0.05]
  - [-0.12, -0.31, 0.05]
  - [0.25, -0.03, 0.25]
velocities:
  - [0.0, 0.0, 0.0]
  - [-0.1, 0.01, 0.01]
  - [0.0, 0.0, 0.0]
  - [0.0, 0.0, 0.0]
  - [0.3, 0.7, 0.0]
times: [0.0, 3.0, 5.0, 8.0, 10.0]
