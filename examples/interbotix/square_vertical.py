"""Trace a 10 cm square in the vertical plane in front of a ReactorX-150 (ROS 1 API, Noetic).

Real arm:   roslaunch interbotix_xsarm_control xsarm_control.launch robot_model:=rx150
            python square_vertical.py
Simulated:  rx150 run-script examples/interbotix/square_vertical.py

A 5-joint arm moves its gripper in straight lines only along its own heading (x) and up/down
(z): ``y`` and ``yaw`` must stay 0 in ``set_ee_cartesian_trajectory``.
"""

from interbotix_xs_modules.arm import InterbotixManipulatorXS


def main():
    bot = InterbotixManipulatorXS("rx150", "arm", "gripper")
    bot.arm.go_to_home_pose()
    bot.arm.set_ee_pose_components(x=0.2, z=0.15)  # lower-near corner
    for dx, dz in ((0.1, 0.0), (0.0, 0.1), (-0.1, 0.0), (0.0, -0.1)):
        if not bot.arm.set_ee_cartesian_trajectory(x=dx, z=dz, moving_time=1.0):
            print("side not reachable; stopping")
            break
    bot.arm.go_to_home_pose()
    bot.arm.go_to_sleep_pose()


if __name__ == "__main__":
    main()
