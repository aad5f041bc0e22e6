"""ROS 2 executables: thin rclpy shells over the pure core (the only place, with :mod:`ballscrew_ros.graph`, that
imports rclpy).

``plant``, ``controller``, ``reference``, ``recorder`` (MCAP bags), ``relay`` (impaired network) and ``player``
(``play``'s node); each executable module has ``main(args=None)``. Shared QoS, stamp and process helpers live in
:mod:`~ballscrew_ros.nodes.common`, declared parameters in :mod:`~ballscrew_ros.nodes.parameters`, the spin loop
in :mod:`~ballscrew_ros.nodes.spin`.
"""

import os

# Loop nodes run SCHED_FIFO (ballscrew_ros.loop.realtime) and a SCHED_FIFO thread must never spin: OpenBLAS's
# worker threads spin-wait for work after each call, so a node process keeps none (set before anything imports
# numpy).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
