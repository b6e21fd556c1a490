"""What the Interbotix API mirror runs on: a simulated driver, clock and session.

``driver`` (the simulated xs_sdk: servos, registers, the time-based profile), ``clock``
(simulated time for ``time.sleep`` and ROS rates), ``session`` (one simulated robot shared by
the mirror's classes), ``ros_standins`` (``rospy`` / ``rclpy`` stand-ins) and ``runner``
(``rx150 run-script``: run an unmodified Interbotix script against the simulator).

May import: ``rx150_env.arm``, ``rx150_env.logs``, ``rx150_env.sim``. Never Gymnasium, a task
or a policy.
"""
