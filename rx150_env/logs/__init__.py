"""Joint logs of what an arm did, real or simulated, from CSV files and ROS bags. No simulator.

``joint_log`` (the ``JointLog`` / ``CommandLog`` types every source becomes), ``csv`` (the
``joints.csv`` / ``commands.csv`` form), ``bags`` (ROS 1 and ROS 2 bags through ``rosbags``,
imported only when a bag is read), ``compression`` (compressed bags decompressed within a
byte budget), ``timing`` (each move's profile times: a ``timing.json`` or inferred from the
motion) and ``read`` (``read_log``: any source, chosen by what the path is). The public
names are re-exported here.

May import: ``rx150_env.arm``, ``rx150_env.errors``, ``rx150_env.yaml_io``. Never MuJoCo,
Gymnasium or torch.
"""

from rx150_env.logs.csv import COMMAND_COLUMNS, JOINT_COLUMNS, read_csv, write_csv
from rx150_env.logs.joint_log import MAX_LOG_BYTES, CommandLog, JointLog, from_episode
from rx150_env.logs.read import read_log

__all__ = [
    "JointLog",
    "CommandLog",
    "JOINT_COLUMNS",
    "COMMAND_COLUMNS",
    "MAX_LOG_BYTES",
    "write_csv",
    "read_csv",
    "read_log",
    "from_episode",
]
