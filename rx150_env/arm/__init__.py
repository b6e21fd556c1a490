"""The arm's mathematics, pure NumPy: DH kinematics, IK, trajectories, the servo profile, grasps.

``kinematics`` (DH table, closed-form FK, joint limits and names), ``ik`` (damped least squares
and the closed-form wrist-pitch solver), ``pose_ik`` (the real API's pose IK), ``trajectory``
(cubic and quintic polynomial trajectories), ``servo_profile`` (the Dynamixel time-based
profile) and ``grasp`` (pick-and-place geometry). Everything works on arrays batched over
leading dimensions.

May import: NumPy, ``rx150_env.errors``, ``rx150_env.yaml_io``. Never MuJoCo, Gymnasium,
SciPy or torch, so that it scores logs from a real arm where no simulator is installed.
"""
