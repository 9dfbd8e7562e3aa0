"""Code and config say what and why: no dates and no tracker numbers in the sources
or the YAMLs (measurements with their dates live in docs/BENCHMARKS.md)."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TREES = ('rev_core', 'rev_msgs_py', 'rev_runtime', 'rev_ros', 'sim_bridge', 'config')
PATTERNS = (re.compile(r'\b20\d\d-\d\d-\d\d\b'), re.compile(r'\bissues? #?\d+', re.IGNORECASE))

pytestmark = pytest.mark.linter


def hits(text: str) -> list:
    """Line numbers (1-based) of `text` holding a date or an issue reference."""
    return [n for n, line in enumerate(text.splitlines(), 1) if any(p.search(line) for p in PATTERNS)]


def test_no_dates_or_issue_numbers_in_code_and_config():
    found = []
    for tree in TREES:
        for path in sorted((ROOT / tree).rglob('*')):
            if path.suffix in ('.py', '.yaml') and path.is_file():
                found += [f'{path.relative_to(ROOT)}:{n}' for n in hits(path.read_text(encoding='utf-8'))]
    assert found == [], 'say what and why instead (figures go to docs/BENCHMARKS.md):\n' + '\n'.join(found)


def test_the_patterns_catch_what_they_should():
    date, tracker = '-'.join(('2026', '12', '22')), ' '.join(('Issue', '#12'))  # built, so this file has neither
    plural = ' '.join(('issues', '3', 'and', '4'))
    assert hits(f'a\nmeasured {date}\nsee {tracker}\n{plural}\n') == [2, 3, 4]
    assert hits('ros2 jazzy 2026\nissue-free\nrate 30 Hz\n') == []
