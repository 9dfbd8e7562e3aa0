"""Journal of a `rev eval` run: one JSON line per finished episode, appended as it finishes.

A crash, a kill -9 or Ctrl-C part-way through a long grid keeps every finished episode: the
journal `OUT/episodes.jsonl` is flushed after each roll-out. `rev eval --resume` reads it back,
checks that it belongs to the same evaluation (task, checkpoints, guidance scale, DDIM steps:
the first line), and runs only the episodes it lacks; outcomes do not depend on which other
episodes ran, so a resumed table equals an uninterrupted one. Once results.json is written the
journal is removed. Without --resume, an unfinished run's journal is kept as
`episodes.jsonl.old` and the run starts afresh. A torn last line (killed mid-write) is skipped.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

JOURNAL_FILE = 'episodes.jsonl'
HEADER_KEYS = ('task', 'checkpoint', 'dp_checkpoint', 'guidance_scale', 'ddim_steps')


class JournalMismatch(ValueError):
    """The journal in --out was written by a different evaluation."""


def outcome_key(o) -> tuple:
    """(method, setting, seed, rep) of an EpisodeOutcome."""
    return (o.method, o.setting, int(o.seed), int(o.rep))


def to_line(o) -> str:
    """One EpisodeOutcome as a JSON line (tcp path rounded to 0.01 mm)."""
    d = asdict(o)
    d['tcp_path'] = np.round(np.asarray(o.tcp_path, dtype=float), 5).tolist()
    d['points'] = np.asarray(o.points, dtype=float).reshape(-1, 3).tolist()
    return json.dumps(d)


def from_record(d: dict):
    """EpisodeOutcome from a journal record."""
    from rev_ros.evaluation.outcomes import EpisodeOutcome
    d = dict(d)
    d['tcp_path'] = np.asarray(d['tcp_path'], dtype=np.float32).reshape(-1, 3)
    d['points'] = np.asarray(d['points'], dtype=float).reshape(-1, 3)
    return EpisodeOutcome(**d)


class Journal:
    """Append-only episode journal of one `rev eval --out DIR`.

    Args:
        out: the evaluation's output directory.
        header: {key: value} for HEADER_KEYS, identifying the evaluation.
        resume: read the finished episodes of an earlier, interrupted run of the same
            evaluation (JournalMismatch if the journal belongs to another).
    """

    def __init__(self, out, header: dict, resume: bool = False):
        self.path = Path(out) / JOURNAL_FILE
        self.header = {k: header.get(k) for k in HEADER_KEYS}
        self.done: dict = {}
        self.set_aside = None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and resume:
            self._read()
        elif self.path.exists():
            self.set_aside = self.path.with_name(JOURNAL_FILE + '.old')
            self.path.replace(self.set_aside)
        if not self.path.exists():
            self.path.write_text(json.dumps({'header': self.header}) + '\n')
        self._file = open(self.path, 'a')

    def _read(self) -> None:
        lines = self.path.read_text().splitlines()
        try:
            first = json.loads(lines[0])['header'] if lines else None
        except (ValueError, KeyError, TypeError):
            first = None
        if first != self.header:
            raise JournalMismatch(f'{self.path} belongs to another evaluation ({first}); '
                                  f'drop --resume or choose another --out')
        for line in lines[1:]:
            try:
                o = from_record(json.loads(line))
            except (ValueError, TypeError, KeyError):
                continue  # the torn last line of a killed run
            self.done[outcome_key(o)] = o

    def append(self, outcomes) -> None:
        """Write finished outcomes and flush them to disk."""
        for o in outcomes:
            self._file.write(to_line(o) + '\n')
            self.done[outcome_key(o)] = o
        self._file.flush()

    def close(self, remove: bool = False) -> None:
        """Close the file; remove it (the results are written) when asked."""
        if not self._file.closed:
            self._file.close()
        if remove:
            self.path.unlink(missing_ok=True)
