"""WISDEM's Fortran CCBlade on the study's baseline propeller, timed per call; run by
case1_evaluation.py in an interpreter that imports ``wisdem`` (no proprotor_jax needed).

Input (stdin, JSON): radii, chord [m], twist [rad] (n stations), hub, tip [m], blades, the
polar (alpha [rad] (na,), reynolds (nr,), cl and cd (nr, na)), v_inf [m/s], rpm, density
[kg/m^3], viscosity [Pa s]. CCBlade is a turbine code: the propeller is the same geometry with
thrust and torque of the opposite sign (checked: -79.64 N, -5.109 N m against the BEMT's 79.69 N,
5.112 N m at 7000 rpm). nSector = 1 (no tilt, yaw or shear), and for comparison with earlier
figures CCBlade's default flow (shear exponent 0.2, 8 azimuth sectors: 8 times the work).

Protocol (a server, so that its calls interleave with the caller's): stdin's first line is the
geometry; the answer is one JSON line [row names, thrust [N], torque [N m]]; then each line
with a row index gets one line back, the seconds of one ``evaluate`` of that row: without
derivatives, with them (``derivatives=True``: analytic derivatives of T, Q, P with respect to
the geometry and the operating point), and with them under CCBlade's default flow.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from wisdem.ccblade.ccblade import CCAirfoil, CCBlade


def rotor(d, derivatives: bool, axisymmetric: bool = True) -> CCBlade:
    """CCBlade of the geometry ``d``; ``axisymmetric``: no shear, one azimuth sector (the
    like-for-like setting); otherwise CCBlade's defaults (shear exponent 0.2 at an 80 m hub
    height, hence 8 azimuth sectors)."""
    af = CCAirfoil(np.rad2deg(d["alpha"]), d["reynolds"], np.asarray(d["cl"]).T, np.asarray(d["cd"]).T)
    n = len(d["radii"])
    flow = dict(shearExp=0.0, hubHt=0.0, nSector=1) if axisymmetric else {}
    return CCBlade(np.asarray(d["radii"]), np.asarray(d["chord"]), np.rad2deg(d["twist"]), [af] * n,
                   d["hub"], d["tip"], B=d["blades"], rho=d["density"], mu=d["viscosity"],
                   derivatives=derivatives, **flow)


ROWS = (("CCBlade (WISDEM, Fortran): value", False, True),
        ("CCBlade (WISDEM, Fortran): value + derivatives", True, True),
        ("CCBlade, its default 8 sectors: value + derivatives", True, False))


def main():
    """Serve timed calls: after the geometry line on stdin, each further line names a row
    index and is answered by one line, the seconds of one ``evaluate`` of that row (timed
    here, no pipe in it); the first answer line is the JSON list of row names, thrust [N]
    and torque [N m]."""
    d = json.loads(sys.stdin.readline())
    rotors = [rotor(d, derivatives, axisymmetric) for _, derivatives, axisymmetric in ROWS]
    out, _ = rotors[0].evaluate([d["v_inf"]], [d["rpm"]], [0.0])
    for r in rotors:
        r.evaluate([d["v_inf"]], [d["rpm"]], [0.0])
    print(json.dumps([[name for name, _, _ in ROWS], -float(out["T"][0]), -float(out["Q"][0])]), flush=True)
    for line in sys.stdin:
        r = rotors[int(line)]
        t0 = time.perf_counter()
        r.evaluate([d["v_inf"]], [d["rpm"]], [0.0])
        print(time.perf_counter() - t0, flush=True)


if __name__ == "__main__":
    main()
