"""Graphs of node processes from one spec: the nodes and their parameters (:mod:`.spec`, :mod:`.axes`), their DDS
domain (:mod:`.domain`), how a process starts (:mod:`.process`) and one supervisor (:mod:`.supervisor`).
bringup, the report's runs (:mod:`.run`) and the tests use it. With ``nodes/``, the only place that imports
rclpy (:mod:`.monitor`, and :func:`.process.preload`)."""
