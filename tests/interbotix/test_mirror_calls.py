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


# ----- the survey's calls (docs/interbotix.md, "rospy / rclpy calls scripts make") ----------
def _ok(capsys, tmp_path: Path, body: str, *opts: str) -> tuple[str, str]:
    script = tmp_path / "s.py"
    script.write_text(body)
    code = main(["run-script", *opts, str(script)])
    out = capsys.readouterr()
    assert code == 0, out.err
    return out.out, out.err


def test_rospy_time_and_duration_arithmetic(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "t0 = rospy.Time.now()\n"
        "rospy.sleep(rospy.Duration(1, 500000000))\n"
        "d = rospy.Time.now() - t0\n"
        "print('d', d.to_sec(), type(d).__name__, d > rospy.Duration(1))\n"
        "print('t', rospy.get_rostime().to_sec(), rospy.Time(2, 5).to_nsec(), "
        "rospy.Time.from_sec(0.25).nsecs)\n"
        "print('sum', (t0 + rospy.Duration.from_sec(0.5)).to_sec(), (d * 2).to_sec(), "
        "rospy.Time.now() > t0)\n",
    )
    assert "d 1.5 RospyDuration True" in out
    assert "t 1.5 2000000005 250000000" in out
    assert "sum 0.5 3.0 True" in out


def test_rospy_parameter_server(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "rospy.set_param('~speed', 0.3)\n"
        "rospy.set_param('/arm/gain', 2)\n"
        "print('get', rospy.get_param('~speed'), rospy.get_param('/arm'), "
        "rospy.get_param('nope', 7), rospy.has_param('arm/gain'), rospy.has_param('nope'))\n"
        "try:\n"
        "    rospy.get_param('missing')\n"
        "except KeyError as e:\n"
        "    print('KeyError', e)\n"
        "rospy.delete_param('/arm')\n"
        "print('after', rospy.has_param('/arm/gain'), rospy.search_param('~speed'))\n",
    )
    assert "get 0.3 {'gain': 2} 7 True False" in out
    assert "KeyError 'missing'" in out
    assert "after False /rx150_sim/speed" in out


def test_rospy_throttled_and_once_logging_on_simulated_time(capsys, tmp_path) -> None:
    _, err = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "for i in range(25):\n"
        "    rospy.logwarn_throttle(1.0, 'throttled %d', i)\n"
        "    rospy.loginfo_once('once %d', i)\n"
        "    rospy.sleep(0.1)\n",
    )
    assert [ln for ln in err.splitlines() if "throttled" in ln] == [
        f"[WARNING] [rospy] throttled {i}" for i in (0, 10, 20)
    ]
    assert [ln for ln in err.splitlines() if "once" in ln] == ["[INFO] [rospy] once 0"]


def test_rospy_timer_oneshot_and_its_event(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "fired = []\n"
        "rospy.Timer(rospy.Duration(0.25), lambda ev: fired.append(ev.current_real.to_sec()), "
        "oneshot=True)\n"
        "t = rospy.Timer(rospy.Duration(0.1), lambda ev: fired.append('r'))\n"
        "rospy.sleep(0.35)\n"
        "t.shutdown()\n"
        "rospy.sleep(1.0)\n"
        "print('fired', fired)\n",
    )
    assert "fired ['r', 'r', 0.25, 'r']" in out


def test_rospy_signal_shutdown_ends_the_loop_and_runs_the_hooks(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "rospy.on_shutdown(lambda: print('hook at', rospy.get_time()))\n"
        "r = rospy.Rate(10)\n"
        "n = 0\n"
        "while not rospy.is_shutdown():\n"
        "    n += 1\n"
        "    if n == 5:\n"
        "        rospy.signal_shutdown('done')\n"
        "    try:\n"
        "        r.sleep()\n"
        "    except rospy.ROSInterruptException:\n"
        "        print('interrupted')\n"
        "print('ended', n)\n"
        "rospy.on_shutdown(lambda: print('end hook'))\n",
        "--max-sim-time",
        "5",
    )
    assert out.splitlines() == ["hook at 0.4", "interrupted", "ended 5", "end hook"]


def test_rospy_wait_for_message(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rospy\n"
        "from sensor_msgs.msg import JointState\n"
        "from interbotix_xs_modules.arm import InterbotixManipulatorXS\n"
        "bot = InterbotixManipulatorXS('rx150', 'arm', 'gripper')\n"
        "js = rospy.wait_for_message('/rx150/joint_states', JointState, timeout=1.0)\n"
        "print('js', js.name[:2], round(js.position[1], 2))\n"
        "t = rospy.get_time()\n"
        "try:\n"
        "    rospy.wait_for_message('/camera/points', object, timeout=2.0)\n"
        "except rospy.ROSException as e:\n"
        "    print('timeout', rospy.get_time() - t, e)\n",
    )
    assert "js ['waist', 'shoulder'] -1.8" in out
    assert "timeout 2.0 timeout exceeded while waiting for message on topic /camera/points" in out


def test_rclpy_spin_once_runs_the_timers_on_simulated_time(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rclpy\n"
        "from rclpy.node import Node\n"
        "rclpy.init()\n"
        "node = Node('x')\n"
        "ticks = []\n"
        "node.create_timer(0.2, lambda: ticks.append(round(node.get_clock().now().nanoseconds"
        " / 1e9, 3)))\n"
        "for _ in range(4):\n"
        "    rclpy.spin_once(node, timeout_sec=1.0)\n"
        "rclpy.spin_once(node, timeout_sec=0.05)\n"
        "print('ticks', ticks, node.get_clock().now().nanoseconds)\n",
    )
    assert "ticks [0.2, 0.4, 0.6, 0.8] 850000000" in out


def test_rclpy_spin_returns_after_shutdown(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rclpy\n"
        "from rclpy.node import Node\n"
        "rclpy.init()\n"
        "node = Node('x')\n"
        "n = [0]\n"
        "def tick():\n"
        "    n[0] += 1\n"
        "    if n[0] == 3:\n"
        "        rclpy.shutdown()\n"
        "node.create_timer(0.5, tick)\n"
        "rclpy.spin(node)\n"
        "print('spun', n[0], node.get_clock().now().nanoseconds / 1e9)\n",
        "--max-sim-time",
        "20",
    )
    assert "spun 3 1.5" in out


def test_rclpy_time_arithmetic_and_parameters(capsys, tmp_path) -> None:
    out, _ = _ok(
        capsys,
        tmp_path,
        "import rclpy\n"
        "from rclpy.node import Node\n"
        "from rclpy.duration import Duration\n"
        "from rclpy.time import Time\n"
        "from rclpy.exceptions import ParameterNotDeclaredException\n"
        "node = Node('x')\n"
        "start = node.get_clock().now()\n"
        "node.get_clock().sleep_for(Duration(seconds=1.25))\n"
        "d = node.get_clock().now() - start\n"
        "print('d', d.nanoseconds, d > Duration(seconds=1), "
        "(start + Duration(seconds=2)).seconds_nanoseconds(), Time(seconds=3).nanoseconds)\n"
        "node.declare_parameter('rate', 5.0)\n"
        "p = node.get_parameter('rate')\n"
        "print('p', p.value, p.get_parameter_value().double_value, node.has_parameter('rate'))\n"
        "try:\n"
        "    node.get_parameter('nope')\n"
        "except ParameterNotDeclaredException:\n"
        "    print('not declared')\n",
    )
    assert "d 1250000000 True (2, 0) 3000000000" in out
    assert "p 5.0 5.0 True" in out
    assert "not declared" in out


def test_rclpy_logger_once_and_throttle(capsys, tmp_path) -> None:
    _, err = _ok(
        capsys,
        tmp_path,
        "from rclpy.node import Node\n"
        "node = Node('x')\n"
        "for i in range(10):\n"
        "    node.get_logger().info(f'tick {i}', throttle_duration_sec=0.3)\n"
        "    node.get_logger().warn('only once', once=True)\n"
        "    node.get_logger().info(f'skip {i}', skip_first=True)\n"
        "    __import__('time').sleep(0.1)\n",
    )
    ticks = [ln.split()[-1] for ln in err.splitlines() if "tick" in ln]
    assert ticks == ["0", "3", "6", "9"]
    assert sum("only once" in ln for ln in err.splitlines()) == 1
    assert [ln.split()[-1] for ln in err.splitlines() if "skip" in ln] == [
        str(i) for i in range(1, 10)
    ]
