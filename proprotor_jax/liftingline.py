"""An independent check of the vortex lattice: radial lifting lines on a rigid helical wake.

The classical moderately loaded propeller lifting line (Lerbs 1952; Wald 1965; as in
Epps & Kimball's OpenProp): B straight radial bound vortices at the quarter chord, one
circulation Gamma_i per station, and behind each blade the trailing vortices Gamma_{j-1} -
Gamma_j shed at the strip edges r_j, each on a rigid helix at the hydrodynamic pitch angle
beta_i(r) = atan((V + u_a) / (Omega r - u_t)) of its edge (interpolated between stations),
without contraction. The bound vortices of the other blades induce nothing on a blade's
radial line in axial flow (their axial velocities cancel in pairs), so only the helices
count. Per station:

    alpha = theta - atan2(V + u_a, Omega r - u_t),  W^2 = (V + u_a)^2 + (Omega r - u_t)^2,
    Gamma = 1/2 W c cl(alpha, Re),
    dT = B [rho Gamma (Omega r - u_t) - 1/2 rho W^2 c cd sin(phi)] dr,
    dQ = B [rho Gamma (V + u_a) + 1/2 rho W^2 c cd cos(phi)] r dr.

It shares no code with :mod:`proprotor_jax.uvlm` (own Biot-Savart sum, own wake, NumPy
and SciPy only; the section polar is the same input data) and none with the BEMT (no
momentum balance: the induction comes from the wake's vortices). Its wake is prescribed, the
lattice's is free and finite, and neither has a hub vortex model beyond the trailing vortex
at the hub edge; tests/test_liftingline.py states and asserts the agreement expected.

It also gives an induced-power budget of any circulation distribution
(:func:`induced_power`): the power P_i = B int rho Gamma (u_a Omega r + u_t V) dr that a
lifting line with that Gamma(r) must spend on its helical wake. For an inviscid rotor
Q Omega - T V = P_i (energy conservation); the lattice's own inviscid power must agree with
this budget of its own circulation.

Units SI, the rotor frame of the package (axis x, free stream +x, rotation about -x).
Not differentiable (a verification tool); everything here is NumPy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.optimize import root

from .atmosphere import Atmosphere
from .geometry import Rotor
from .performance import propulsive_efficiency

FOUR_PI = 4.0 * np.pi


@dataclass(frozen=True)
class HelicalWake:
    """Discretization of the prescribed wake.

    length: axial length of each helix [tip radii] (the far end is left open; 20 R leaves
        a relative error of about (R / 2L)^2 = 6e-4 in the induced velocity at the disk).
    first_step_deg, max_step_deg: angular step of the straight pieces that approximate each
        helix, growing geometrically from the first (next to the blade) to the largest.
    growth: ratio of consecutive angular steps.
    """

    length: float = 20.0
    first_step_deg: float = 0.25
    max_step_deg: float = 5.0
    growth: float = 1.05

    def __post_init__(self):
        if not (self.length > 0 and 0 < self.first_step_deg <= self.max_step_deg and self.growth >= 1.0):
            raise ValueError(f"HelicalWake: need length > 0, 0 < first_step_deg <= max_step_deg, "
                             f"growth >= 1; got {self}")

    def angles(self, total_angle: float) -> np.ndarray:
        """Wake age angles [rad] from 0 to ``total_angle`` (rad of rotation)."""
        steps, step, total = [], np.deg2rad(self.first_step_deg), 0.0
        big = np.deg2rad(self.max_step_deg)
        while total < total_angle:
            steps.append(step)
            total += step
            step = min(step * self.growth, big)
        return np.concatenate([[0.0], np.cumsum(steps)])


@dataclass(frozen=True)
class LiftingLineResult:
    """Lifting-line solution: per-station arrays (n,) and rotor totals (SI)."""

    radii: np.ndarray
    gamma: np.ndarray  # [m^2/s] per blade
    u_axial: np.ndarray  # induced axial velocity at the line (+x) [m/s]
    u_tangential: np.ndarray  # induced tangential velocity, along the rotation [m/s]
    alpha: np.ndarray  # [rad]
    cl: np.ndarray
    cd: np.ndarray
    thrust: float  # [N]
    torque: float  # [N m]
    induced_power: float  # [W], B int rho Gamma (u_a Omega r + u_t V) dr
    efficiency: float
    iterations: int


def _helix_segments(edges, pitch_tan, num_blades, tip_radius, wake: HelicalWake, v_axial_scale):
    """Straight pieces (a, b) (num_blades, n_edges, K, 3) of the trailing helices.

    Blade k leaves from azimuth 2 pi k / B (from +y, in the sense of rotation); a wake
    point shed psi ago sits at azimuth psi_k - psi and x = r psi tan(beta)."""
    x_per_rad = edges * pitch_tan  # axial advance per radian of wake age [m]
    slowest = max(float(np.min(x_per_rad)), 1e-6 * tip_radius) * v_axial_scale
    total = wake.length * tip_radius / slowest
    psi = wake.angles(total)
    k = 2.0 * np.pi * np.arange(num_blades) / num_blades
    az = k[:, None, None] - psi[None, None, :]  # (B, 1, K+1)
    r = edges[None, :, None]
    x = np.broadcast_to(x_per_rad[None, :, None] * psi[None, None, :], (num_blades, edges.size, psi.size))
    pts = np.stack([x, r * np.cos(az) + 0 * x, -r * np.sin(az) + 0 * x], -1)
    return pts[:, :, :-1], pts[:, :, 1:]


def _segment_velocity(points, a, b):
    """Velocity (N, E, 3) at points (N, 3) per unit circulation of the pieces a -> b grouped
    by edge (..., E, K, 3) (all blades summed), Biot-Savart for straight filaments."""
    out = np.zeros((points.shape[0],) + a.shape[-3:-2] + (3,))
    a = np.moveaxis(a, -3, 0).reshape(a.shape[-3], -1, 3)  # (E, M, 3)
    b = np.moveaxis(b, -3, 0).reshape(b.shape[-3], -1, 3)
    for e in range(a.shape[0]):
        r1 = points[:, None, :] - a[e][None]
        r2 = points[:, None, :] - b[e][None]
        cross = np.cross(r1, r2)
        c2 = np.einsum("nmk,nmk->nm", cross, cross)
        n1, n2 = np.linalg.norm(r1, axis=-1), np.linalg.norm(r2, axis=-1)
        r0 = b[e] - a[e]
        dot = np.einsum("mk,nmk->nm", r0, r1 / n1[..., None] - r2 / n2[..., None])
        coef = dot / (FOUR_PI * np.maximum(c2, 1e-30))
        out[:, e] = np.einsum("nm,nmk->nk", coef, cross)
    return out


class Stations(NamedTuple):
    """Where a lifting line carries its circulation: control radii (n,) and the edges (n+1,)
    between which each station's circulation is constant [m], and the blade count."""

    radii: np.ndarray
    edges: np.ndarray
    num_blades: int

    @classmethod
    def of_rotor(cls, rotor: Rotor) -> "Stations":
        """The rotor's stations and segment edges (hub, midpoints, tip)."""
        return cls(np.asarray(rotor.radii), np.asarray(rotor.segment_edges()), rotor.num_blades)


def influence(stations: Stations | Rotor, pitch_tan_edges, wake: HelicalWake = HelicalWake()):
    """(A_axial, A_tangential), each (n, n): induced axial (+x) and tangential (along the
    rotation) velocity at the control points per unit circulation Gamma_i of each station,
    for trailing helices of the pitch tangents ``pitch_tan_edges`` (n+1,) at the edges."""
    if isinstance(stations, Rotor):
        stations = Stations.of_rotor(stations)
    radii, edges = stations.radii, stations.edges
    a, b = _helix_segments(edges, np.asarray(pitch_tan_edges), stations.num_blades,
                           float(edges[-1]), wake, 1.0)
    points = np.stack([np.zeros_like(radii), radii, np.zeros_like(radii)], -1)
    vel = _segment_velocity(points, a, b)  # (n, n+1, 3): per unit strength of each edge's vortex
    # the vortex of edge j carries Gamma_{j-1} - Gamma_j (towards the wake): station i enters
    # edge i with -1 and edge i+1 with +1
    n = radii.size
    shed = np.zeros((n + 1, n))
    shed[np.arange(n), np.arange(n)] = -1.0
    shed[np.arange(1, n + 1), np.arange(n)] = 1.0
    per_station = np.einsum("iek,es->isk", vel, shed)
    # blade 1 lies along +y and moves toward -z: tangential = -z component
    return per_station[..., 0], -per_station[..., 2]


def _edge_values(stations: Stations, values):
    """(n+1,) values at the edges from station values (n,): linear between stations,
    linear extrapolation to the end edges."""
    radii, edges = stations.radii, stations.edges
    inner = np.interp(edges[1:-1], radii, values)
    hub = values[0] + (values[1] - values[0]) * (edges[0] - radii[0]) / (radii[1] - radii[0])
    tip = values[-1] + (values[-1] - values[-2]) * (edges[-1] - radii[-1]) / (radii[-1] - radii[-2])
    return np.concatenate([[hub], inner, [tip]])


def _pitch_tangent(stations: Stations, omega, v_inf, ua, ut):
    tan_station = (v_inf + ua) / np.maximum(omega * stations.radii - ut, 1e-9)
    return np.maximum(_edge_values(stations, tan_station), 1e-4)


def _loads(stations: Stations, chord, omega, v_inf, air, gamma, ua, ut, cd):
    radii, dr = stations.radii, np.diff(stations.edges)
    c = np.asarray(chord)
    va, vt = v_inf + ua, omega * radii - ut
    w2 = va * va + vt * vt
    phi = np.arctan2(va, vt)
    b, rho = stations.num_blades, float(air.density)
    dt = b * (rho * gamma * vt - 0.5 * rho * w2 * c * cd * np.sin(phi)) * dr
    dq = b * (rho * gamma * va + 0.5 * rho * w2 * c * cd * np.cos(phi)) * radii * dr
    p_ind = b * np.sum(rho * gamma * (ua * omega * radii + ut * v_inf) * dr)
    return float(dt.sum()), float(dq.sum()), float(p_ind)


def solve(rotor: Rotor, v_inf: float, omega: float, air: Atmosphere | None = None, *,
          viscous: bool = True, wake: HelicalWake = HelicalWake(), tol: float = 1e-10,
          max_wake_updates: int = 30) -> LiftingLineResult:
    """Lifting-line solution of ``rotor`` in axial flow ``v_inf`` [m/s] at ``omega`` [rad/s].

    The circulation solves Gamma = 1/2 W c cl(alpha) (scipy.optimize.root) on a fixed wake;
    the wake pitch is then updated from the new induced velocities, until the circulation
    changes by less than ``tol`` relative. ``viscous``: section drag from the polar (off:
    the potential-flow lifting line, cl from the polar all the same). Prandtl-Glauert is not
    applied (compare with the other models' Prandtl-Glauert off).

    Raises ValueError for a rotor with precone or bad operating point; RuntimeError when the
    iteration does not converge.
    """
    air = Atmosphere() if air is None else air
    if float(np.asarray(rotor.precone)) != 0.0:
        raise ValueError("rotor.precone: the lifting line supports precone = 0 only")
    if not (np.isfinite(v_inf) and v_inf >= 0):
        raise ValueError(f"v_inf must be finite and >= 0, got {v_inf}")
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"omega must be finite and > 0, got {omega}")
    stations = Stations.of_rotor(rotor)
    radii, c, theta = (np.asarray(x) for x in (rotor.radii, rotor.chord, rotor.twist))
    rho, mu = float(air.density), float(air.viscosity)
    area = np.pi * float(rotor.tip_radius) ** 2

    def sections(gamma, ax, at):
        ua, ut = ax @ gamma, at @ gamma
        va, vt = v_inf + ua, omega * radii - ut
        w = np.hypot(va, vt)
        alpha = theta - np.arctan2(va, vt)
        cl, cd = (np.asarray(x) for x in rotor.section_coefficients(alpha, rho * w * c / mu))
        return ua, ut, w, alpha, cl, (cd if viscous else 0.0 * cd)

    # start: momentum-theory axial induction of a guess thrust, no swirl
    w0 = np.hypot(v_inf, omega * radii)
    gamma = 0.5 * w0 * c * 2 * np.pi * (theta - np.arctan2(v_inf, omega * radii)) * 0.5
    guess_t = max(rotor.num_blades * rho * np.sum(gamma * omega * radii * np.asarray(rotor.segment_lengths())), 1e-6)
    ua0 = 0.5 * (-v_inf + np.sqrt(v_inf**2 + 2 * guess_t / (rho * area)))
    pitch = _pitch_tangent(stations, omega, v_inf, np.full_like(radii, ua0), np.zeros_like(radii))
    for it in range(1, max_wake_updates + 1):
        ax, at = influence(stations, pitch, wake)

        def residual(g, ax=ax, at=at):  # bound now: solved within this iteration
            _, _, w, _, cl, _ = sections(g, ax, at)
            return g - 0.5 * w * c * cl

        sol = root(residual, gamma, method="hybr", tol=1e-12)
        if not sol.success and np.max(np.abs(residual(sol.x))) > 1e-10 * max(np.max(np.abs(sol.x)), 1e-12):
            raise RuntimeError(f"lifting line: the circulation did not converge ({sol.message})")
        change = np.max(np.abs(sol.x - gamma)) / max(np.max(np.abs(sol.x)), 1e-12)
        gamma = sol.x
        ua, ut, w, alpha, cl, cd = sections(gamma, ax, at)
        pitch = _pitch_tangent(stations, omega, v_inf, ua, ut)
        if change < tol and it > 1:
            break
    else:
        raise RuntimeError(f"lifting line: the wake pitch did not settle in {max_wake_updates} updates")
    thrust, torque, p_ind = _loads(stations, c, omega, v_inf, air, gamma, ua, ut, cd)
    eta = float(propulsive_efficiency(thrust, torque, omega, v_inf))
    return LiftingLineResult(radii, gamma, ua, ut, alpha, cl, np.asarray(cd) * np.ones_like(cl),
                             thrust, torque, p_ind, eta, it)


def induced_power(stations: Stations | Rotor, gamma, v_inf: float, omega: float,
                  air: Atmosphere | None = None, *, wake: HelicalWake = HelicalWake(),
                  tol: float = 1e-12, max_wake_updates: int = 50):
    """Induced power [W] that the circulation ``gamma`` (n,) [m^2/s] per blade, constant over
    each station's interval (``stations``: a :class:`Stations` or a rotor's own), costs on a
    rigid helical wake at its own hydrodynamic pitch (iterated), and the inviscid thrust [N]
    Kutta-Joukowski gives it: (P_i, T_inviscid, u_axial, u_tangential).

    The energy budget of an inviscid rotor with that circulation: Q Omega = T V + P_i."""
    air = Atmosphere() if air is None else air
    if isinstance(stations, Rotor):
        stations = Stations.of_rotor(stations)
    gamma = np.asarray(gamma, dtype=np.float64)
    radii = stations.radii
    ua, ut = np.zeros_like(radii), np.zeros_like(radii)
    for _ in range(max_wake_updates):
        ax, at = influence(stations, _pitch_tangent(stations, omega, v_inf, ua, ut), wake)
        new_ua, new_ut = ax @ gamma, at @ gamma
        change = max(np.max(np.abs(new_ua - ua)), np.max(np.abs(new_ut - ut)))
        ua, ut = new_ua, new_ut
        if change < tol * max(1.0, np.max(np.abs(ua))):
            break
    thrust, _, p_ind = _loads(stations, np.zeros_like(radii), omega, v_inf, air, gamma, ua, ut,
                              np.zeros_like(radii))
    return p_ind, thrust, ua, ut


__all__ = ["HelicalWake", "LiftingLineResult", "Stations", "solve", "induced_power", "influence"]
