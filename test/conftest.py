"""Test-session environment: DDS stays on loopback, and each run gets its own ROS domain.

A value the user already set wins. Child processes started by tests inherit both variables.
"""
import os

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# Domain ids 0..101 are safe on every platform; spread parallel runs by process id.
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
os.environ.setdefault('PYTHONUNBUFFERED', '1')
os.environ.setdefault('OMP_NUM_THREADS', '2')


import pytest  # noqa: E402


@pytest.fixture(scope='session')
def tiny_checkpoints(tmp_path_factory):
    """A ReV and a dp_concat checkpoint of 4 anchors x 3 steps (a 6-step episode), 2 steps trained."""
    from rev_core.synthetic import make_demos, tiny_config
    from rev_core.train import train
    root = tmp_path_factory.mktemp('tiny')
    demos = make_demos(3, seed=0)
    for method in ('rev', 'dp_concat'):
        train(demos, tiny_config(n1=4, n2=3, steps=2), root / method, progress=False, method=method)
    return root / 'rev', root / 'dp_concat'
