"""Regenerate docs/api.md, the API reference, from the package's docstrings.

    python docs/make_api.py

Each module's public names (its ``__all__``) with their signatures and docstrings; classes
list their public methods and properties: what the code says about itself (usage in
docs/tutorial.md and docs/howto.md).
"""

from __future__ import annotations

import importlib
import inspect
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "api.md"

#: (module, names or None for its __all__), in reading order.
MODULES = [
    ("proprotor_jax", ["Atmosphere", "Polar", "naca0012", "Design", "Rotor", "baseline_design",
                       "rotor_from_design", "rpm_to_omega", "omega_to_rpm"]),
    ("proprotor_jax.bemt", None),
    ("proprotor_jax.acoustics", None),
    ("proprotor_jax.uvlm", None),
    ("proprotor_jax.constraints", None),
    ("proprotor_jax.performance", None),
    ("proprotor_jax.validation", None),
    ("proprotor_jax.spline", None),
    ("proprotor_jax.airfoil", ["station_coefficients", "station_max_lift"]),
    ("proprotor_jax.sections", None),
    ("proprotor_jax.settings", ["CaseSettings", "RotorConfig", "SectionConfig", "WingConfig", "CompileKey",
                                "load_polar", "file_digest"]),
    ("proprotor_jax.problem", ["DesignProblem", "analyze", "case_air", "case_rotor", "case_settings", "design_from_scaled",
                               "load_initial_design", "design_from_result", "experiments_dir"]),
    ("proprotor_jax.observer_sets", None),
    ("proprotor_jax.multipoint_config", None),
    ("proprotor_jax.multipoint_model", None),
    ("proprotor_jax.multipoint", None),
    ("proprotor_jax.multipoint_run", None),
    ("proprotor_jax.resume_guard", None),
    ("proprotor_jax.optimizers", None),
    ("proprotor_jax.openmdao", None),
    ("proprotor_jax.sweeps", None),
    ("proprotor_jax.sweeps.bases", ["SweepBase", "read_base", "multipoint_keys", "multipoint_task_settings"]),
    ("proprotor_jax.plotting.acoustics", None),
    ("proprotor_jax.plotting.design", ["plot_design_comparison", "plot_convergence"]),
    ("proprotor_jax.plotting.sweep", ["plot_sweep_front", "plot_multistart_spread",
                                          "plot_multipoint_front"]),
]


def _signature(obj) -> str:
    try:
        return str(inspect.signature(obj))
    except (TypeError, ValueError):
        return "(...)"


def _doc(obj) -> str:
    doc = inspect.getdoc(obj) or "(no docstring)"
    return doc.strip()


def _block(text: str) -> str:
    """A docstring as a fenced block: keeps its Args/Returns layout as written."""
    return "```text\n" + text + "\n```"


def _members(cls):
    out = []
    for name, member in inspect.getmembers(cls):
        if name.startswith("_"):
            continue
        raw = inspect.getattr_static(cls, name, None)
        owner = next((k for k in cls.__mro__ if name in vars(k)), None)
        if owner is None or owner.__module__.split(".")[0] != "proprotor_jax":
            continue  # inherited from equinox, OpenMDAO, ...
        if isinstance(raw, property):
            out.append((name, "property", "", _doc(raw)))
        elif isinstance(raw, (classmethod, staticmethod)) or inspect.isfunction(raw):
            out.append((name, "method", _signature(member), _doc(member)))
    return out


def document(module_name: str, names):
    try:
        mod = importlib.import_module(module_name)
    except ImportError as exc:  # an optional extra (openmdao) missing
        return [f"## `{module_name}`", "", f"(not importable here: {exc})", ""]
    names = names if names is not None else list(getattr(mod, "__all__", []))
    lines = [f"## `{module_name}`", "", _block(_doc(mod)) if mod.__doc__ else "", ""]
    for name in names:
        obj = getattr(mod, name, None)
        if obj is None:
            continue
        if inspect.isclass(obj):
            lines += [f"### class `{name}{_signature(obj)}`", "", _block(_doc(obj)), ""]
            for mname, kind, sig, doc in _members(obj):
                first = doc.split("\n\n")[0].replace("\n", " ")
                lines.append(f"- {kind} `{mname}{sig}`: {first}")
            lines.append("")
        elif callable(obj):
            lines += [f"### `{name}{_signature(obj)}`", "", _block(_doc(obj)), ""]
        elif inspect.ismodule(obj):
            # a submodule: its first docstring line, not its repr (which holds a machine path)
            lines += [f"### module `{obj.__name__}`", "", _doc(obj).split("\n\n")[0], ""]
        else:
            lines += [f"### `{name}`", "", f"constant: `{obj!r}`"[:300], ""]
    return lines


def main() -> int:
    sys.path.insert(0, str(ROOT))
    lines = ["# API reference", "",
             "Generated from the docstrings by `python docs/make_api.py`; do not edit by hand.",
             "Units are SI, angles in radians; frames and signs: [theory.md](theory.md).", ""]
    lines += ["Contents: " + ", ".join(f"[`{m}`](#{m.replace('.', '')})" for m, _ in MODULES), ""]
    for module_name, names in MODULES:
        lines += document(module_name, names)
    OUT.write_text("\n".join(lines).rstrip() + "\n")
    print(OUT)
    return 0


if __name__ == "__main__":
    sys.exit(main())
