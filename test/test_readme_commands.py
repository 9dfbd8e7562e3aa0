"""The README's commands run as written, its links resolve, and it stays a short user's guide.

Commands come from the README's fenced ```bash blocks and from its `rev ...` code spans (the tables):
every `rev <sub> [<subsub>]` answers `--help` with exit 0 (run as `python -m rev_ros.cli.main`, as a
fresh clone has no `rev` on PATH before bootstrap), every `bash bootstrap.sh X` names a case of
bootstrap.sh, and every `ros2 run rev_ros X` / `ros2 launch rev_ros F` names an installed
executable / a launch file. Relative links of README.md and docs/*.md point at existing files (and
at existing headings when they carry an anchor).
"""
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / 'README.md'
MAX_LINES = 400
HELP_TIMEOUT_S = 60

FENCE = re.compile(r'^[ \t]*```bash\n(.*?)^[ \t]*```', re.S | re.M)
INLINE_REV = re.compile(r'`(rev [a-z][^`]*)`')
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')
DATE = re.compile(r'\b20\d\d-\d\d-\d\d\b')
ISSUE = re.compile(r'\bissue \d+', re.I)


def readme_text() -> str:
    return README.read_text()


def bash_commands(text: str) -> list:
    """Every simple command of the README's ```bash blocks: continuations joined, comments cut,
    split at && || ; and |."""
    commands = []
    for block in FENCE.findall(text):
        joined = re.sub(r'\\\n\s*', ' ', block)
        for line in joined.splitlines():
            line = re.sub(r'(^|\s)#.*$', '', line).strip()
            for part in re.split(r'&&|\|\||;|\|', line):
                if part.strip():
                    commands.append(part.strip())
    return commands


def inline_rev_commands(text: str) -> list:
    """The `rev ...` code spans outside the fenced blocks (the command table, the results table, prose)."""
    outside = re.sub(r'^[ \t]*```.*?^[ \t]*```', '', text, flags=re.S | re.M)
    return [span.strip() for span in INLINE_REV.findall(outside)]


def rev_words(command: str):
    """The words after `rev` of a `rev ...` or `bash bootstrap.sh rev ...` command, else None."""
    words = shlex.split(command)
    if words[:1] == ['rev']:
        return words[1:]
    if words[:3] == ['bash', 'bootstrap.sh', 'rev']:
        return words[3:]
    return None


def all_commands(text: str) -> list:
    return bash_commands(text) + inline_rev_commands(text)


def run_help(words: list) -> subprocess.CompletedProcess:
    env = dict(os.environ, OMP_NUM_THREADS='1', PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, '-m', 'rev_ros.cli.main', *words, '--help'], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=HELP_TIMEOUT_S)


def subcommands_in_help(help_text: str) -> set:
    """Sub-commands a parser's --help lists first among its positional arguments ({a,b,c})."""
    found = re.search(r'^positional arguments:\n\s+\{([a-z0-9_,-]+)\}', help_text, re.M)
    return set(found.group(1).split(',')) if found else set()


def bootstrap_cases() -> set:
    script = (ROOT / 'bootstrap.sh').read_text()
    body = script[script.index('case "$cmd" in'):script.index('esac')]
    return {name for name in re.findall(r'^\s*([a-z][a-z0-9_-]*)\)', body, re.M)}


def installed_executables() -> set:
    setup = (ROOT / 'setup.py').read_text()
    nodes = set(re.findall(r"^\s*'([a-z_]+)':\s*'[a-z_.]+:main'", setup, re.M))
    return nodes | {'rev'}


def github_anchor(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading."""
    text = heading.strip().lower().replace('`', '')
    text = re.sub(r'[^\w\- ]', '', text)
    return text.replace(' ', '-')


def anchors_of(path: Path) -> set:
    anchors, seen = set(), {}
    in_fence = False
    for line in path.read_text().splitlines():
        if line.startswith('```'):
            in_fence = not in_fence
        if in_fence or not re.match(r'#{1,6} ', line):
            continue
        base = github_anchor(line.lstrip('#'))
        count = seen.get(base, 0)
        anchors.add(base if count == 0 else f'{base}-{count}')
        seen[base] = count + 1
    return anchors


def test_readme_is_a_short_guide():
    lines = readme_text().count('\n')
    assert lines <= MAX_LINES, f'README.md has {lines} lines (at most {MAX_LINES}): move reference material to docs/'


def test_readme_has_no_dates_or_tracker_numbers():
    text = readme_text()
    assert DATE.findall(text) == [], 'dated figures belong in docs/BENCHMARKS.md'
    assert ISSUE.findall(text) == [], 'tracker numbers belong in CHANGELOG.md or docs/'


def test_readme_lists_the_commands_it_promises():
    commands = all_commands(readme_text())
    for needed in ('bash bootstrap.sh demo', 'bash bootstrap.sh test'):
        assert any(c.startswith(needed) for c in commands), needed
    subs = {rev_words(c)[0] for c in commands if rev_words(c)}
    assert {'demo', 'record-demos', 'train', 'eval', 'report', 'bench', 'bags', 'info'} <= subs


def test_bootstrap_commands_are_cases_of_bootstrap_sh():
    cases = bootstrap_cases()
    assert {'demo', 'test', 'rev'} <= cases
    for command in bash_commands(readme_text()):
        words = shlex.split(command)
        if words[:2] == ['bash', 'bootstrap.sh']:
            assert len(words) > 2 and words[2] in cases, f'{command!r}: not a case of bootstrap.sh {sorted(cases)}'


def test_ros2_commands_name_shipped_executables_and_launch_files():
    executables = installed_executables()
    for command in bash_commands(readme_text()):
        words = shlex.split(command)
        if words[:3] == ['ros2', 'run', 'rev_ros']:
            assert words[3] in executables, f'{command!r}: no console script {words[3]!r} in setup.py'
        if words[:3] == ['ros2', 'launch', 'rev_ros']:
            assert (ROOT / 'launch' / words[3]).is_file(), f'{command!r}: no launch/{words[3]}'


@pytest.mark.slow
def test_every_rev_command_of_the_readme_answers_help():
    """`rev <sub> [<subsub>] --help` exits 0 for every rev command the README shows, and lists every
    option the README passes to it."""
    commands = [words for words in map(rev_words, all_commands(readme_text())) if words is not None]
    wanted = {}
    for words in commands:
        assert words and not words[0].startswith('-'), f'rev {" ".join(words)}: no sub-command'
        wanted.setdefault(words[0], set())
        if len(words) > 1 and re.fullmatch(r'[a-z][a-z0-9-]*', words[1]):
            wanted[words[0]].add(words[1])
    helps = {}
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2)) as pool:
        for sub, runs in zip(wanted, pool.map(run_help, [[sub] for sub in wanted])):
            assert runs.returncode == 0, f'rev {sub} --help: exit {runs.returncode}\n{runs.stderr[-2000:]}'
            helps[(sub,)] = runs.stdout
        nested = [(sub, word) for sub in wanted for word in sorted(wanted[sub])
                  if word in subcommands_in_help(helps[(sub,)])]
        for key, runs in zip(nested, pool.map(run_help, [list(k) for k in nested])):
            assert runs.returncode == 0, f'rev {" ".join(key)} --help: exit {runs.returncode}\n{runs.stderr[-2000:]}'
            helps[key] = runs.stdout
    for words in commands:
        key = tuple(words[:2]) if tuple(words[:2]) in helps else (words[0],)
        for option in (w.split('=')[0] for w in words if w.startswith('--')):
            assert re.search(rf'(^|[\s\[,]){re.escape(option)}\b', helps[key], re.M), \
                f'rev {" ".join(words)}: `rev {" ".join(key)} --help` has no {option}'


@pytest.mark.parametrize('doc', ['README.md'] + sorted(p.relative_to(ROOT).as_posix()
                                                       for p in (ROOT / 'docs').glob('*.md')))
def test_relative_links_resolve(doc):
    path = ROOT / doc
    text = re.sub(r'^[ \t]*```.*?^[ \t]*```', '', path.read_text(), flags=re.S | re.M)
    broken = []
    for target in LINK.findall(text):
        if re.match(r'[a-z][a-z0-9+.-]*:', target):
            continue  # http:, https:, mailto:
        file_part, _, anchor = target.partition('#')
        dest = (path.parent / file_part).resolve() if file_part else path
        if not dest.exists():
            broken.append(f'{target} (no such file)')
        elif anchor and dest.suffix == '.md' and anchor not in anchors_of(dest):
            broken.append(f'{target} (no such heading)')
    assert broken == [], f'{doc}: ' + ', '.join(broken)
