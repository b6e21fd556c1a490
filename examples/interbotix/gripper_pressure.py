"""Open and close the ReactorX-150 gripper at low and full pressure (ROS 2 API).

Real arm:   ros2 launch interbotix_xsarm_control xsarm_control.launch.py robot_model:=rx150
            python3 gripper_pressure.py
Simulated:  rx150 run-script examples/interbotix/gripper_pressure.py

The gripper servo runs in PWM mode: pressure p sends lower + p * (upper - lower) PWM
(150..350 by default) until the fingers reach their limit or stall on an object.
"""

from interbotix_common_modules.common_robot.robot import robot_shutdown, robot_startup
from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS


def main():
    bot = InterbotixManipulatorXS(
        robot_model="rx150", group_name="arm", gripper_name="gripper", gripper_pressure=0.0
    )
    robot_startup()
    bot.gripper.grasp(2.0)
    bot.gripper.release(2.0)
    bot.gripper.set_pressure(1.0)
    bot.gripper.grasp(2.0)
    print(f"closed at {bot.gripper.get_finger_position():.4f} m")
    bot.gripper.release(2.0)
    print(f"open at {bot.gripper.get_finger_position():.4f} m")
    robot_shutdown()


if __name__ == "__main__":
    main()
