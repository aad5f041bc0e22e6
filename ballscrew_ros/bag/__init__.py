"""Bags: write (:class:`BagWriter`), load (:func:`load`) and recover (:func:`recover`) rosbag2 MCAP recordings.

Pure Python over rosbags / mcap; the ROS recorder node lives in ``ballscrew_ros.nodes.recorder``.
"""

from ballscrew_ros.bag.errors import BagError
from ballscrew_ros.bag.load import Run, iter_messages, load, namespaces
from ballscrew_ros.bag.recover import RecoveryReport, recover
from ballscrew_ros.bag.stats import RecordingStats
from ballscrew_ros.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagWriter",
    "RecordingStats",
    "RecoveryReport",
    "Run",
    "iter_messages",
    "load",
    "namespaces",
    "recover",
]
