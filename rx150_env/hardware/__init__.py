"""The real RX150 without ROS: a Dynamixel Protocol 2.0 driver and a simulated servo chain.

``protocol`` (packets, CRC-16, byte stuffing; pure), ``control_table`` (the XM430-W350 and
XL430-W250 control tables and units; pure), ``rx150`` (the arm's servos: IDs, models, the
Interbotix motor config and modes; pure), ``driver`` (``RX150Driver``: the arm over
``dynamixel_sdk``, in radians, with its safety rules; imports no simulator), ``chain_sim``
(``SimulatedChain``: six simulated servos answering Protocol 2.0 on a pseudo-terminal, moved by
MuJoCo through the Interbotix simulated driver) and ``xs_driver`` (the Interbotix API mirror's
driver interface on the real bus, for ``rx150 run-script --hardware``).

May import: ``rx150_env.arm``, ``rx150_env.logs``, ``rx150_env.errors``, ``rx150_env.yaml_io``;
``chain_sim`` and ``xs_driver`` also ``rx150_env.sim`` and ``rx150_env.interbotix`` (the
simulated servos and the mirror's session). ``protocol``, ``control_table``, ``rx150`` and
``driver`` never reach MuJoCo, Gymnasium or the simulator (``tests/test_layering.py``).
"""
