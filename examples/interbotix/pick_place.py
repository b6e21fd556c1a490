"""Pick and place with Cartesian moves on a ReactorX-150 (ROS 2 API, humble and later).

Real arm:   ros2 launch interbotix_xsarm_control xsarm_control.launch.py robot_model:=rx150
            python3 pick_place.py
Simulated:  rx150 run-script examples/interbotix/pick_place.py
"""

import math

from interbotix_common_modules.common_robot.robot import robot_shutdown, robot_startup
from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS


def main():
    bot = InterbotixManipulatorXS(robot_model="rx150", group_name="arm", gripper_name="gripper")
    robot_startup()
    # Faster moves. Not through the constructor: on ROS 2 its moving_time never reaches the
    # servos (they keep 2.0 s while the API waits 1.5 s); a later call that changes it does.
    bot.arm.set_trajectory_time(moving_time=1.5, accel_time=0.3)
    if bot.arm.group_info.num_joints < 5:
        bot.get_node().logfatal("This demo requires the robot to have at least 5 joints!")
        robot_shutdown()
        return

    bot.arm.go_to_home_pose()
    # Above the pick point, gripper pitched down 60 degrees, open.
    bot.arm.set_ee_pose_components(x=0.22, y=0.0, z=0.15, pitch=math.radians(60))
    bot.gripper.release()
    bot.arm.set_ee_cartesian_trajectory(z=-0.08)  # straight down
    bot.gripper.grasp()
    bot.arm.set_ee_cartesian_trajectory(z=0.08)  # straight up
    # Carry it round to the place point (the same move mirrored by the waist) and set it down.
    bot.arm.set_single_joint_position(joint_name="waist", position=math.pi / 2)
    bot.arm.set_ee_cartesian_trajectory(x=0.04, z=-0.08)
    bot.gripper.release()
    bot.arm.set_ee_cartesian_trajectory(x=-0.04, z=0.08)
    bot.arm.go_to_home_pose()
    bot.arm.go_to_sleep_pose()
    robot_shutdown()


if __name__ == "__main__":
    main()
