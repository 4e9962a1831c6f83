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


class InnerCheckpoint:
    """The latest state inside an optimizer iteration (one JSON object, replaced atomically on
    each write), for optimizers whose iterations are long: the augmented Lagrangian's inner
    minimization. ``read`` returns None when there is none or it is unreadable."""

    def __init__(self, path):
        self.path = pathlib.Path(path)

    def write(self, state: dict) -> None:
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(state) + "\n")
        os.replace(tmp, self.path)  # a crash leaves the old or the new checkpoint, never half of one

    def read(self):
        if not self.path.is_file():
            return None
        try:
            return json.loads(self.path.read_text())
        except json.JSONDecodeError:
            return None

    def clear(self) -> None:
        self.path.unlink(missing_ok=True)
