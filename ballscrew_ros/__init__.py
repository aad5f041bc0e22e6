"""ballscrew_ros: a networked ball-screw servo axis with LuGre friction and sliding-mode controllers.

The numeric core (``physics``, ``control``, ``reference``, ``sim``, ``metrics``, ``analysis``) is pure
Python + numpy and never imports rclpy; the ROS 2 executables in ``nodes`` are thin shells over it.
"""

__version__ = "0.1.0"
