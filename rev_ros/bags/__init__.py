"""Episode bags: one standard rosbag2 directory per episode (layout in `rev_ros.bags.layout`).

Written and read with rosbags only (no rclpy); the recorder node writes the same layout.
"""
from rev_ros.bags.errors import BadMessageError, BagError, CorruptBagError, MissingTopicError, WrongRobotError
from rev_ros.bags.read import find_bags, load_episodes, read_episode
from rev_ros.bags.writer import BagWriter, write_episode

# INTERFACES.md names the reader's result RecordedEpisode; it is the EpisodeLog.
from rev_ros.rollout.episode_log import EpisodeLog as RecordedEpisode

__all__ = ['BagWriter', 'BagError', 'BadMessageError', 'CorruptBagError', 'MissingTopicError',
           'WrongRobotError', 'RecordedEpisode', 'find_bags', 'load_episodes', 'read_episode',
           'write_episode']
