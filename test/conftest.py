"""Test-session environment: DDS stays on loopback, and each run gets its own ROS domain.

A value the user already set wins. Child processes started by tests inherit both variables.
"""
import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# Domain ids 0..101 are safe on every platform; spread parallel runs by process id.
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('PYTHONUNBUFFERED', '1')
os.environ.setdefault('OMP_NUM_THREADS', '2')
