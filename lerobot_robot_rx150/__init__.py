"""LeRobot follower plugin for the real RX150: ``--robot.type=rx150_follower``.

Importing this package registers ``RX150FollowerConfig`` as LeRobot's robot type
``rx150_follower``; LeRobot then builds ``RX150Follower`` (``rx150_follower.py``) from it, which
drives the arm's six Dynamixel servos through the project's driver
(``rx150_env.hardware.driver.RX150Driver``) with the simulator's joint names and units
(``<joint>.pos``: rad x 5, the gripper's finger in m). LeRobot imports plugins it finds by
their distribution's name; this one ships inside ``rx150-env``, so name it on the command
line::

    lerobot-replay --robot.discover_packages_path=lerobot_robot_rx150 \\
        --robot.type=rx150_follower --robot.port=/dev/ttyUSB0 \\
        --dataset.repo_id=rx150/reach-scripted --dataset.root=DATASET --dataset.episode=0

Needs LeRobot (``.venv-lerobot``, docs/lerobot.md) and dynamixel-sdk (the ``hardware`` extra;
docs/hardware.md). May import ``rx150_env`` (the ``hardware`` driver, the arm's finger limits,
the gripper's crank from ``interbotix.sim.driver``) and LeRobot; ``rx150_env`` never imports
this package.
"""

from lerobot_robot_rx150.config_rx150_follower import ROBOT_TYPE, RX150FollowerConfig
from lerobot_robot_rx150.rx150_follower import KEYS, RX150Follower

__all__ = ["RX150FollowerConfig", "RX150Follower", "ROBOT_TYPE", "KEYS"]
