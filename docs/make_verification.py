"""Regenerate docs/verification.md from the validation tests' own printed measurements.

    python docs/make_verification.py            # default (fast) validation tests
    python docs/make_verification.py --slow     # also the long cases (pytest -m slow)

Runs ``pytest -v -s`` on the validation test modules (the tests print their measured errors
against ../shared/reference data, analytic solutions and finite differences), parses which
test printed what and whether it passed, and writes one table per module. Nothing here
computes a number: every value in verification.md is a line a test printed.
"""

from __future__ import annotations

import argparse
import datetime
import pathlib
import platform
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "verification.md"

#: Validation modules, from the splines up to the design problem (missing ones are skipped).
MODULES = {
    "tests/test_spline.py": "Splines (PCHIP, Akima) vs SciPy",
    "tests/test_constraints.py": "Curvature and KS aggregation",
    "tests/test_geometry_airfoil.py": "Geometry and polars",
    "tests/test_bemt_reference.py": "BEMT vs CCBlade.jl reference cases (T1-T5)",
    "tests/test_bemt_gradients.py": "BEMT gradients vs finite differences",
    "tests/test_bemt_apc.py": "BEMT vs APC 10x5 wind-tunnel data",
    "tests/test_acoustics_kernels.py": "Acoustics kernels: advanced time, F1A vs F1, re-sampling",
    "tests/test_acoustics_reference.py": "Acoustics vs AcousticAnalogies.jl and ANOPP2",
    "tests/test_acoustics_rotor.py": "Rotor noise: invariances, gradients, metrics",
    "tests/test_bpm_reference.py": "BPM airfoil self-noise vs NASA RP-1218",
    "tests/test_rotor_broadband.py": "Rotor broadband and total noise: geometry, invariances, gradients",
    "tests/test_uvlm_kernel.py": "UVLM Biot-Savart kernel",
    "tests/test_uvlm_wing.py": "UVLM wings: steady tables, impulsive start, Theodorsen",
    "tests/test_uvlm_rotor.py": "UVLM rotor vs BEMT, periodicity",
    "tests/test_uvlm_gradients.py": "UVLM gradients vs finite differences",
    "tests/test_uvlm_energy.py": "UVLM energy: the inviscid lattice below the actuator disk at 101 designs",
    "tests/test_liftingline.py": "UVLM vs an independent lifting line: energy budget and agreement",
    "tests/test_validation_rotors.py": "Measured rotors: DJI 9443 hover and tones, Beaver at incidence",
    "tests/test_problem.py": "The design problem: whole-chain gradients",
    "tests/test_optimize.py": "Optimizers: SLSQP vs augmented Lagrangian, resume",
    "tests/test_openmdao.py": "OpenMDAO component: check_partials, check_totals, SLSQP",
}

_NODE = re.compile(r"^(tests/[\w/]+\.py::\S+)\s?(.*)$")
_STATUS = re.compile(r"(PASSED|FAILED|SKIPPED|XFAIL|XPASS|ERROR)(\s+\(.*\))?(\s+\[\s*\d+%\])?\s*$")


def parse(text: str) -> list[dict]:
    """[{"test", "status", "lines"}] from ``pytest -v -s`` output."""
    tests, cur = [], None
    for raw in text.splitlines():
        m = _NODE.match(raw)
        if m:
            cur = {"test": m.group(1), "status": None, "lines": []}
            tests.append(cur)
            raw = m.group(2)
        if cur is None or cur["status"] is not None:
            continue
        s = _STATUS.search(raw)
        body = raw[: s.start()] if s else raw
        if body.strip():
            cur["lines"].append(body.strip())
        if s:
            cur["status"] = s.group(1)
    return tests


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slow", action="store_true", help="include the tests marked slow")
    ap.add_argument("--python", default=sys.executable)
    args = ap.parse_args(argv)
    modules = [m for m in MODULES if (ROOT / m).is_file()]
    cmd = [args.python, "-m", "pytest", "-v", "-s", "-p", "no:cacheprovider", "-o", "addopts=",
           "-m", "slow or not slow" if args.slow else "not slow", *modules]
    print("running:", " ".join(cmd[2:]), file=sys.stderr)
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    tests = parse(proc.stdout)
    tail = [ln for ln in proc.stdout.splitlines() if ln.startswith("=") and ("passed" in ln or "failed" in ln)]
    lines = [
        "# Verification",
        "",
        "Regenerate with one command (from the repository root):",
        "",
        "```bash",
        "python docs/make_verification.py" + (" --slow" if args.slow else "") + "   # add --slow for the long cases",
        "```",
        "",
        "Every number below was printed by a test in `tests/` while it compared the code with",
        "reference data in `../shared/reference` (CCBlade.jl, AcousticAnalogies.jl, ANOPP2, vortex",
        "lattice tables, textbook values), analytic solutions or central finite differences. The",
        "tolerances are the ones each test asserts, in its source under `tests/`.",
        "",
        f"Generated {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')} on {platform.platform()} "
        f"(Python {platform.python_version()}); pytest: {tail[-1].strip('= ') if tail else 'no summary'}"
        + ("" if args.slow else "; tests marked slow not run."),
        "",
    ]
    by_module: dict[str, list[dict]] = {}
    for t in tests:
        by_module.setdefault(t["test"].split("::")[0], []).append(t)
    for mod in modules:
        lines += [f"## {MODULES[mod]}", "", f"`{mod}`", ""]
        rows = by_module.get(mod, [])
        if not rows:
            lines += ["(no tests collected)", ""]
            continue
        lines += ["| test | result | measured (as printed) |", "|---|---|---|"]
        for t in rows:
            name = t["test"].split("::", 1)[1]
            msg = "<br>".join(ln.replace("|", "\\|") for ln in t["lines"]) or "-"
            lines.append(f"| `{name}` | {t['status'] or '?'} | {msg} |")
        lines.append("")
    OUT.write_text("\n".join(lines) + "\n")
    print(f"wrote {OUT} ({len(tests)} tests)", file=sys.stderr)
    return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
