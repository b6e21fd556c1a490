"""Pick a 3 cm cube off the desk and put it down at a second point (ROS 2 API, humble and later).

The arm's base stands on the desk, so the desk top is z = 0 of the API's frame. The cube lies
with its centre at PICK (a face towards the arm); the script puts it down with its centre at
PLACE. Top-down grasp: pitch pi/2; on a 5-joint arm the yaw is atan2(y, x), so the cube turns
with the waist and only its position is placed.

Real arm:   ros2 launch interbotix_xsarm_control xsarm_control.launch.py robot_model:=rx150
            (a 3 cm cube at PICK on the desk the arm stands on), then python3 pick_place_table.py
Simulated:  rx150 run-script --scene table --cube 0.25 0 --place 0.2 0.15 \\
                examples/interbotix/pick_place_table.py
"""

import math

from interbotix_common_modules.common_robot.robot import robot_shutdown, robot_startup
from interbotix_xs_modules.xs_robot.arm import InterbotixManipulatorXS

CUBE = 0.03  # cube edge (m)
PICK = (0.25, 0.0)  # cube centre (x, y) on the desk before (m)
PLACE = (0.20, 0.15)  # ... and after: 25 cm out, 37 degrees to the left
# ee_gripper_link above the desk for the pinch: 1 cm above the cube's centre, so the finger
# pads (they reach 15.7 mm beyond that point) cover its upper two thirds and the fingertips
# stay ~9 mm clear of the desk even with a few mm of servo droop.
GRASP_Z = CUBE / 2 + 0.010
CLEARANCE = 0.06  # approach / retreat height above GRASP_Z (m): the lifted cube clears 4.5 cm
DOWN = math.pi / 2  # gripper pitch: pointing straight down


def main():
    # The default gripper pressure, 0.5: grasp() pushes at 250 PWM (28 % duty) until stalled
    # on the cube, enough for a 28 g cube (even 150 PWM, pressure 0, holds it).
    bot = InterbotixManipulatorXS(robot_model="rx150", group_name="arm", gripper_name="gripper")
    robot_startup()
    # Not through the constructor: on ROS 2 its moving_time never reaches the servos.
    bot.arm.set_trajectory_time(moving_time=1.5, accel_time=0.3)
    if bot.arm.group_info.num_joints < 5:
        bot.get_node().logfatal("This demo requires the robot to have at least 5 joints!")
        robot_shutdown()
        return

    bot.arm.go_to_home_pose()
    bot.gripper.release()  # open wide before coming down over the cube
    ok = True
    for (x, y), action in ((PICK, bot.gripper.grasp), (PLACE, bot.gripper.release)):
        _, reached = bot.arm.set_ee_pose_components(x=x, y=y, z=GRASP_Z + CLEARANCE, pitch=DOWN)
        ok = ok and reached
        # Straight down and up: z of the trajectory frame (the base turned to the gripper's
        # yaw) is the base's vertical, whatever the pitch.
        ok = ok and bot.arm.set_ee_cartesian_trajectory(z=-CLEARANCE)
        action()
        ok = ok and bot.arm.set_ee_cartesian_trajectory(z=CLEARANCE)
    bot.arm.go_to_home_pose()
    bot.arm.go_to_sleep_pose()
    robot_shutdown()
    if not ok:
        raise SystemExit("a move failed: see the log above")


if __name__ == "__main__":
    main()
