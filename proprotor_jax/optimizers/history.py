"""Incremental optimization history: one JSON record per iteration, appended and flushed.

A killed run loses at most the iteration in progress; ``read_history`` returns what was
written so that ``--resume`` can continue from the last record.
"""

from __future__ import annotations

import json
import os
import pathlib


class HistoryWriter:
    """Appends records (dicts of JSON-serializable values) to a JSON-lines file."""

    def __init__(self, path, resume: bool = False):
        self.path = pathlib.Path(path) if path is not None else None
        self.records: list[dict] = []
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if resume and self.path.is_file():
            self.records = read_history(self.path)
            # rewrite the complete records only: a line torn by a crash must not swallow the
            # first record appended after it
            self.path.write_text("".join(json.dumps(r) + "\n" for r in self.records))
        else:
            self.path.write_text("")

    def append(self, record: dict) -> None:
        self.records.append(record)
        if self.path is None:
            return
        with open(self.path, "a") as fh:
            fh.write(json.dumps(record) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def read_history(path) -> list[dict]:
    """All complete records of a history file (a torn last line from a crash is skipped)."""
    out = []
    for line in pathlib.Path(path).read_text().splitlines():
        if not line.strip():
            continue
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return out
