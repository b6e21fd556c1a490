"""What real scripts call: ``rospy.get_time()``, log calls with format arguments, and the ROS 1
core's public service proxies (``srv_get_info``, ``srv_set_reg``, ...), called as a script would.
"""

from __future__ import annotations

from pathlib import Path

from rx150_env.cli.app import main


def _run(capsys, tmp_path: Path, body: str) -> tuple[int, str, str]:
    script = tmp_path / "s.py"
    script.write_text(body)
    code = main(["run-script", str(script)])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_rospy_time_and_formatted_logging(capsys, tmp_path) -> None:
    code, out, err = _run(
        capsys,
        tmp_path,
        "import rospy, rclpy\n"
        "rospy.init_node('n')\n"
        "rospy.sleep(1.5)\n"
        "print('t', rospy.get_time())\n"
        "rospy.loginfo('moved %d goals in %.1f s', 3, 1.5)\n"
        "rospy.logwarn('plain %s')\n"
        "rclpy.logging.get_logger('x').info('n=%d' % 4)\n",
    )
    assert code == 0, err
    assert "t 1.5" in out
    assert "moved 3 goals in 1.5 s" in err and "plain %s" in err and "n=4" in err


def test_ros1_core_service_proxies(capsys, tmp_path) -> None:
    code, out, err = _run(
        capsys,
        tmp_path,
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\n"
        "info = bot.core.srv_get_info('group', 'arm')\n"
        "print('joints', list(info.joint_names))\n"
        "bot.core.srv_set_reg(cmd_type='single', name='waist', reg='Profile_Velocity', value=40)\n"
        "print('reg', list(bot.core.srv_get_reg('single', 'waist', 'Profile_Velocity').values))\n"
        "bot.core.srv_torque('group', 'arm', True)\n",
    )
    assert code == 0, err
    assert "joints ['waist', 'shoulder', 'elbow', 'wrist_angle', 'wrist_rotate']" in out
    assert "reg [40]" in out
