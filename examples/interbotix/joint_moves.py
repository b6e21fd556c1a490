"""Joint-space moves on a ReactorX-150 (ROS 1 API, Noetic): positional arguments, as the
Interbotix demos write them.

Real arm:   roslaunch interbotix_xsarm_control xsarm_control.launch robot_model:=rx150
            python joint_moves.py
Simulated:  rx150 run-script examples/interbotix/joint_moves.py
"""

import time

from interbotix_xs_modules.arm import InterbotixManipulatorXS


def main():
    bot = InterbotixManipulatorXS("rx150", "arm", "gripper", moving_time=1.5, accel_time=0.3)
    bot.arm.go_to_home_pose()
    # Every pose keeps the gripper well above the floor (the arm stands on it): rx150
    # run-script reports a link touching the floor or a joint short of its goal.
    ok = bot.arm.set_joint_positions([-1.0, 0.0, 0.3, 0.0, -0.3])
    print("set_joint_positions:", ok)
    bot.arm.set_single_joint_position("wrist_angle", 0.8)
    bot.arm.set_single_joint_position("waist", 1.0, 2.0, 0.5)  # 2.0 s from now on
    # A non-blocking move: the script's own sleep lets it happen.
    bot.arm.set_joint_positions([0.0, 0.0, 0.0, 0.0, 0.0], blocking=False)
    time.sleep(2.0)
    print("commands:", [round(q, 3) for q in bot.arm.get_joint_commands()])
    bot.arm.go_to_home_pose(1.5, 0.75)
    bot.arm.go_to_sleep_pose()


if __name__ == "__main__":
    main()
