"""ROS 2 executables: thin rclpy shells over the pure core (the only place that imports rclpy).

``plant``, ``controller``, ``reference``, ``recorder`` (MCAP bags), ``relay`` (impaired network) and ``bringup``
(process supervisor); each module has ``main(args=None)``. Shared QoS, parameter and executor helpers live in
:mod:`ballscrew_ros.nodes.common`.
"""
