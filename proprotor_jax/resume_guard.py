"""The settings record beside a run's history (settings.json) and the guard that refuses to
resume a history under another problem: a changed config would otherwise mix two problems in
one history. Used by ``proprotor-jax optimize`` for single-point cases
(:func:`record_case_settings`) and by :mod:`proprotor_jax.multipoint_run` for multi-point
studies (:func:`refuse_changed_settings`)."""

from __future__ import annotations

import hashlib
import json
import os
import pathlib


def refuse_changed_settings(stored: dict, current: dict, folder: pathlib.Path, ignore=()) -> None:
    """Raise ValueError naming the top-level keys whose values differ between the ``stored``
    and ``current`` settings (both already reduced to what must agree), except ``ignore``.

    Raises:
        ValueError: "config: cannot resume FOLDER: its history was written with different
            settings for [KEYS]; ...".
    """
    changed = sorted(k for k in set(stored) | set(current)
                     if k not in ignore and stored.get(k) != current.get(k))
    if changed:
        raise ValueError(f"config: cannot resume {str(folder)!r}: its history was written "
                         f"with different settings for {changed}; move the folder aside or "
                         f"restore the config")


def record_case_settings(settings, path: pathlib.Path, resume: bool) -> None:
    """Record the case settings beside the history; refuse to resume a history written under
    different settings (a changed config would otherwise mix two problems in one history)."""
    current = _portable(settings.to_json(), path.parent)  # tuples -> lists
    # the polar's content beside its path: a resume after an edit of the file is refused
    current["rotor"]["polar_sha256"] = _polar_digest(current["rotor"], path.parent)
    if resume and path.is_file():
        stored = _portable(json.loads(path.read_text()), path.parent)
        # a setting added after the history was written counts as its default there, also
        # inside a table (a history from before [rotor] existed was written for the default,
        # the study's rotor; one from before [rotor] camber for flat sections)
        stored = _with_defaults(stored, type(settings)().to_json())
        a, b = comparable_case_settings(stored, path.parent), comparable_case_settings(current, path.parent)
        # the iteration limit, the method and the gradient's memory policy may change between
        # passes; the problem may not
        refuse_changed_settings(a, b, path.parent, ignore=("maxiter", "method", "checkpoint_steps"))
    path.write_text(json.dumps(current, indent=2) + "\n")


def _with_defaults(stored: dict, defaults: dict) -> dict:
    """``stored`` with the keys it lacks taken from ``defaults``, table by table."""
    out = {**defaults, **stored}
    for key, value in defaults.items():
        if isinstance(value, dict) and isinstance(stored.get(key), dict):
            out[key] = _with_defaults(stored[key], value)
    return out


def _portable(settings: dict, folder: pathlib.Path) -> dict:
    """The settings with design-source paths relative to the results folder, so that a checkout
    moved or cloned elsewhere can still resume its runs (older files stored absolute paths)."""
    for key in ("initial_design", "reference_design"):
        value = settings.get(key)
        if isinstance(value, str) and pathlib.Path(value).is_absolute():
            settings[key] = os.path.relpath(value, folder.resolve())
    rotor = settings.get("rotor")
    if isinstance(rotor, dict) and isinstance(rotor.get("polar"), str) and pathlib.Path(rotor["polar"]).is_absolute():
        settings["rotor"] = {**rotor, "polar": os.path.relpath(rotor["polar"], folder.resolve())}
    return settings


def _comparable_sections(rotor: dict) -> dict:
    """A settings.json rotor table whose [[rotor.section]] entries are stood for by their
    content (fraction and the files' SHA-256, as the compile key compares them), not paths."""
    sections = rotor.get("sections")
    if not isinstance(sections, list):
        return rotor
    keep = ("fraction", "polar_sha256", "contour_sha256")
    return {**rotor, "sections": [{k: s.get(k) for k in keep} if isinstance(s, dict) else s
                                  for s in sections]}


def _polar_digest(rotor: dict, folder: pathlib.Path) -> str | None:
    """SHA-256 of the polar file of a settings.json rotor table (its path relative to
    ``folder`` or absolute), None where the file is missing."""
    if not isinstance(rotor.get("polar"), str):  # a sectioned rotor: digests per section
        return None
    polar = pathlib.Path(rotor["polar"])
    polar = polar if polar.is_absolute() else folder.resolve() / polar
    return hashlib.sha256(polar.read_bytes()).hexdigest() if polar.is_file() else None


def comparable_case_settings(settings: dict, folder: pathlib.Path) -> dict:
    """Portable settings with the rotor's polar file stood for by its content (SHA-256: the
    one recorded in settings.json when it was written, else the file's now), so that the same
    polar at another path (the package's copy, a config's data folder) compares equal and an
    edited polar file does not."""
    rotor = settings.get("rotor")
    if isinstance(rotor, dict):
        rotor = _comparable_sections(rotor)
        settings = {**settings, "rotor": rotor}
    if not (isinstance(rotor, dict) and isinstance(rotor.get("polar"), str)):
        return settings
    rotor = dict(rotor)
    digest = rotor.pop("polar_sha256", None) or _polar_digest(rotor, folder)
    if digest is not None:
        rotor["polar"] = "sha256:" + digest
    return {**settings, "rotor": rotor}


__all__ = ["record_case_settings", "comparable_case_settings", "refuse_changed_settings"]
