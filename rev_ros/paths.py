"""Where the package's shared data (config/, checkpoints/) lives, however it was installed.

Order: a source checkout (editable install), then `<sys.prefix>/share/rev_ros` (pip install),
then the ament index (colcon install on a ROS machine).
"""
import os
import sys
from functools import lru_cache
from pathlib import Path

PACKAGE = 'rev_ros'


@lru_cache(maxsize=1)
def share_dir() -> Path:
    """Directory holding `config/` (and `checkpoints/`) for this installation."""
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / 'config' / 'robots' / 'piper.urdf').is_file():
        return checkout
    prefixed = Path(sys.prefix) / 'share' / PACKAGE
    if (prefixed / 'config').is_dir():
        return prefixed
    if os.environ.get('AMENT_PREFIX_PATH'):
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE))
    raise FileNotFoundError(
        f'cannot find the {PACKAGE} share directory (config/robots/piper.urdf) '
        f'next to {checkout} or under {prefixed}')


def config_path(*parts: str) -> Path:
    """Path of a file under the installed `config/` directory, e.g. config_path('tasks', 'lift.yaml')."""
    return share_dir().joinpath('config', *parts)


def checkpoint_path(*parts: str) -> Path:
    """Path under the installed `checkpoints/` directory."""
    return share_dir().joinpath('checkpoints', *parts)
