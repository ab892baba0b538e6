"""rosbag2 (MCAP) recording and reading of mocap sessions."""

from .io import BagError, read_bag_messages, record_bag

__all__ = ["BagError", "read_bag_messages", "record_bag"]
