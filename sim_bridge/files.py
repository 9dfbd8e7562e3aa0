"""Where the shared `config/` directory lives (checkout, pip install or colcon install).

sim_bridge does not import rev_ros, so it finds the data the same way rev_ros.paths does.
"""
import os
import sys
from functools import lru_cache
from pathlib import Path

PACKAGE = 'rev_ros'


@lru_cache(maxsize=1)
def config_dir() -> Path:
    """Directory holding robots/piper.urdf, tasks/*.yaml and sim.yaml."""
    checkout = Path(__file__).resolve().parent.parent / 'config'
    if (checkout / 'robots' / 'piper.urdf').is_file():
        return checkout
    prefixed = Path(sys.prefix) / 'share' / PACKAGE / 'config'
    if prefixed.is_dir():
        return prefixed
    if os.environ.get('AMENT_PREFIX_PATH'):
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE)) / 'config'
    raise FileNotFoundError(f'cannot find the {PACKAGE} config directory next to {checkout}')


def config_file(*parts: str) -> Path:
    """Path of a file below config/, e.g. config_file('tasks', 'lift.yaml')."""
    return config_dir().joinpath(*parts)
