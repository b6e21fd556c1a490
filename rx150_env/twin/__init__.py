"""The digital twin: real-arm logs in, an identified model out.

``replay`` (drive the simulated arm with a log's commands and compare), ``sysid`` (identify
servo gains, damping, friction, armature and delay from logs) and ``excite`` (generate an
Interbotix script that excites the joints for identification).

May import: ``rx150_env.arm``, ``rx150_env.logs``, ``rx150_env.sim``. Never Gymnasium, a task
or a policy.
"""
