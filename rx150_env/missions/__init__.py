"""Missions and their scoring, pure NumPy: the report's waypoint plan and the DH check of a log.

``mission`` (timed Cartesian waypoints, their cubic reference and random missions, loaded from
YAML with size limits) and ``scoring`` (DH FK of logged joints against the reference: RMS, max
error, waypoints reached, lag).

May import: ``rx150_env.arm``, ``rx150_env.errors``, ``rx150_env.yaml_io``. Never MuJoCo,
Gymnasium or torch.
"""
