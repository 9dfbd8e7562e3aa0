"""package.xml declares every package the code imports: each third-party import of the
shipped packages maps to an exec_depend, or to the documented pip-only list."""
import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ('rev_core', 'rev_msgs_py', 'rev_runtime', 'rev_ros', 'sim_bridge', 'launch')
OWN = {'rev_core', 'rev_msgs_py', 'rev_runtime', 'rev_ros', 'sim_bridge'}
# Python module -> rosdep key, where they differ.
ROSDEP_KEY = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml', 'cv2': 'python3-opencv',
              'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest'}

pytestmark = pytest.mark.linter


def third_party_imports():
    found = {}
    for package in SHIPPED:
        for path in (ROOT / package).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text())):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level:
                    names = [node.module]
                for name in names:
                    top = name.split('.')[0]
                    if top not in sys.stdlib_module_names and top not in OWN:
                        found.setdefault(top, str(path.relative_to(ROOT)))
    return found


def declared():
    text = (ROOT / 'package.xml').read_text()
    tree = ET.fromstring(text)
    depends = {e.text for tag in ('depend', 'exec_depend') for e in tree.iter(tag)}
    pip_only = re.search(r'pip-only dependencies \(no rosdep keys\): ([^-]+)-->', text).group(1)
    return depends, {name.strip().split('.')[0] for name in pip_only.split(',')}


def test_every_import_is_declared():
    depends, pip_only = declared()
    missing = {mod: where for mod, where in third_party_imports().items()
               if ROSDEP_KEY.get(mod, mod) not in depends and mod not in pip_only}
    assert missing == {}, f'imported but not in package.xml: {missing}'


def test_the_check_sees_the_message_packages():
    imports = third_party_imports()
    assert {'rclpy', 'diagnostic_msgs', 'rcl_interfaces', 'torch'} <= set(imports)
