"""BEMT solve: inflow -> per-station roots -> loads -> thrust, torque, power, efficiency.

Integration of the loads (``quadrature``):

* "trapezoid" (default, CCBlade.jl's ``thrusttorque``): trapezoid rule over
  [R_hub, r_1, ..., r_n, R_tip] with zero load at the hub and at the tip,
  T = B int Np cos(precone) dr, Q = B int Tp r cos(precone) dr.
* "segments": midpoint sum over the station segments of ``rotor.segment_edges()`` (interfaces
  midway between stations, first = R_hub, last = R_tip), the elements the acoustics uses:
  T = B sum Np_i cos(precone) dr_i, Q = B sum Tp_i r_i cos(precone) dr_i.

Non-dimensional coefficients (docs/theory.md §2) use D = 2 R_tip cos(precone),
n = Omega / (2 pi): CT = T/(rho n^2 D^4), CQ = Q/(rho n^2 D^5), CP = 2 pi CQ, J = V/(n D).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..atmosphere import Atmosphere
from ..geometry import Rotor
from ..performance import propulsive_efficiency
from ..validation import as_concrete_array, check_count
from . import corrections
from .residual import Config, StationInputs, uninduced_speed
from .root import solve_stations

QUADRATURES = ("trapezoid", "segments")
RESIDUAL_TOLERANCE = 1e-9  # |R(phi*)| above this marks a station as not converged

_TRACE_COUNT = [0]  # incremented each time the solver core is traced (no-retrace tests)


class BEMTSolution(eqx.Module):
    """Result of a BEMT solve.

    Rotor totals (scalars): thrust [N], torque [N m], power = torque * omega [W], efficiency
    = T V / P (0 where T <= 0 or P <= 0; a propeller quantity).
    Per station (n,), per blade: Np, Tp [N/m] on the blade (propeller convention: Np > 0 thrust,
    Tp > 0 opposes rotation; CCBlade's turbine convention when solved with turbine=True),
    phi, alpha [rad], cl, cd, cn, ct, a, ap (induction factors), u, v [m/s] (induced
    velocities times the effective loss factor G), W [m/s] (relative speed), F (Prandtl
    loss), G, residual (R at phi), converged (bool: bracket found and |R| <= 1e-9).
    Operating point: v_inf [m/s], omega [rad/s], density [kg/m^3], diameter = 2 R_tip
    cos(precone) [m].
    """

    thrust: jnp.ndarray
    torque: jnp.ndarray
    power: jnp.ndarray
    efficiency: jnp.ndarray
    Np: jnp.ndarray
    Tp: jnp.ndarray
    phi: jnp.ndarray
    alpha: jnp.ndarray
    cl: jnp.ndarray
    cd: jnp.ndarray
    cn: jnp.ndarray
    ct: jnp.ndarray
    a: jnp.ndarray
    ap: jnp.ndarray
    u: jnp.ndarray
    v: jnp.ndarray
    W: jnp.ndarray
    F: jnp.ndarray
    G: jnp.ndarray
    residual: jnp.ndarray
    converged: jnp.ndarray
    v_inf: jnp.ndarray
    omega: jnp.ndarray
    density: jnp.ndarray
    diameter: jnp.ndarray

    @property
    def all_converged(self):
        """True when every station converged."""
        return jnp.all(self.converged, axis=-1)

    @property
    def rev_per_second(self):
        return self.omega / (2.0 * jnp.pi)

    @property
    def CT(self):
        """Thrust coefficient T / (rho n^2 D^4)."""
        n = self.rev_per_second
        return self.thrust / (self.density * n**2 * self.diameter**4)

    @property
    def CQ(self):
        """Torque coefficient Q / (rho n^2 D^5)."""
        n = self.rev_per_second
        return self.torque / (self.density * n**2 * self.diameter**5)

    @property
    def CP(self):
        """Power coefficient P / (rho n^3 D^5) = 2 pi CQ."""
        return 2.0 * jnp.pi * self.CQ

    @property
    def J(self):
        """Advance ratio V / (n D)."""
        return self.v_inf / (self.rev_per_second * self.diameter)


def integrate_loads(rotor: Rotor, Np, Tp, quadrature: str = "trapezoid"):
    """Thrust and torque (T [N], Q [N m]) of B blades from per-blade loads Np, Tp (n,) [N/m].

    See the module docstring for the two rules. Loads may carry leading batch axes.
    """
    if quadrature not in QUADRATURES:
        raise ValueError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    cc = jnp.cos(rotor.precone)
    r = rotor.radii
    if quadrature == "segments":
        dr = rotor.segment_lengths()
        thrust = jnp.sum(Np * dr, axis=-1)
        torque = jnp.sum(Tp * r * dr, axis=-1)
    else:
        rfull = jnp.concatenate([rotor.hub_radius[None], r, rotor.tip_radius[None]])
        pad = [(0, 0)] * (jnp.ndim(Np) - 1) + [(1, 1)]
        thrust = jnp.trapezoid(jnp.pad(Np, pad), rfull, axis=-1)
        torque = jnp.trapezoid(jnp.pad(Tp * r, pad), rfull, axis=-1)
    b = rotor.num_blades
    return b * cc * thrust, b * cc * torque


def windturbine_coefficients(thrust, torque, v_hub, omega, density, rotor: Rotor):
    """Wind-turbine normalization (CCBlade.jl's nondim "windturbine"): (CP, CT, CQ).

    With Rp = R_tip cos(precone), A = pi Rp^2, q = rho V^2 / 2: CP = Q Omega/(q A V),
    CT = T/(q A), CQ = Q/(q Rp A).
    """
    rp = rotor.tip_radius * jnp.cos(rotor.precone)
    area = jnp.pi * rp**2
    q = 0.5 * density * v_hub**2
    return torque * omega / (q * area * v_hub), thrust / (q * area), torque / (q * rp * area)


@eqx.filter_jit
def _solve_core(cfg: Config, quadrature: str, inp: StationInputs, omega, v_inf):
    _TRACE_COUNT[0] += 1
    _, found, res, out = solve_stations(cfg, inp)
    converged = (found > 0) & (jnp.abs(res) <= RESIDUAL_TOLERANCE)
    # still air (Vx = Vy = 0): no bracket exists; the exact solution is zero load
    still = uninduced_speed(inp) <= 1e-6 * np.sqrt(2.0)
    converged = converged | still
    out = {k: jnp.where(still, 0.0, val) for k, val in out.items()}
    res = jnp.where(still, 0.0, res)
    rotor = inp.rotor
    thrust, torque = integrate_loads(rotor, out["Np"], out["Tp"], quadrature)
    return BEMTSolution(
        thrust=thrust, torque=torque, power=torque * omega,
        efficiency=propulsive_efficiency(thrust, torque, omega, v_inf),
        residual=res, converged=converged, v_inf=v_inf, omega=omega,
        density=inp.air.density, diameter=2.0 * rotor.tip_radius * jnp.cos(rotor.precone),
        **out,
    )


# ---------------------------------------------------------------------------------------
# public entry points


def _check_scalar(value, name, positive=False):
    arr = as_concrete_array(value, name)
    if arr is None:
        return
    if arr.ndim != 0:
        raise ValueError(f"{name} must be a scalar (vmap for batches), got shape {arr.shape}")
    if not np.isfinite(arr):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {float(arr)}")
    if positive and not arr > 0:
        raise ValueError(f"{name} must be > 0, got {float(arr)}")


ROOT_FINDERS = ("auto", "native", "jax")


def _config(turbine, tip_loss, mach_correction, reynolds_correction, bracket_points, iterations,
            root_finder="auto"):
    for name, flag in (("turbine", turbine), ("mach_correction", mach_correction)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ValueError(f"{name} must be True or False, got {flag!r}")
    if root_finder not in ROOT_FINDERS:
        raise ValueError(f"root_finder must be one of {ROOT_FINDERS}, got {root_finder!r}")
    if root_finder == "native":
        from . import native

        if not native.available():
            raise ValueError(f"root_finder: the native root finder is unavailable ({native.unavailable_reason()})")
    return Config(
        root_finder=root_finder,
        turbine=bool(turbine),
        tip=corrections.tip_loss_mode(tip_loss),
        reynolds=corrections.check_reynolds_correction(reynolds_correction),
        bracket_points=check_count(bracket_points, "bracket_points", 2),
        iterations=check_count(iterations, "iterations", 1),
    )


def _as_air(air):
    if air is None:
        air = Atmosphere()
    if not isinstance(air, Atmosphere):
        raise ValueError(f"air must be a proprotor_jax.Atmosphere, got {type(air)}")
    # arrays, not Python floats: the jitted core must not treat them as static (retracing)
    return Atmosphere(
        density=jnp.asarray(air.density, dtype=jnp.float64),
        speed_of_sound=jnp.asarray(air.speed_of_sound, dtype=jnp.float64),
        viscosity=jnp.asarray(air.viscosity, dtype=jnp.float64),
    )


def _check_mach(mach_correction, inp):
    if not mach_correction:
        return
    w0 = as_concrete_array(uninduced_speed(inp), "inflow")
    c0 = as_concrete_array(inp.air.speed_of_sound, "air.speed_of_sound")
    if w0 is not None and c0 is not None and np.max(w0) / c0 >= 1.0:
        raise ValueError(
            f"mach_correction: section Mach number {np.max(w0) / c0:.3f} >= 1; Prandtl-Glauert "
            "needs subsonic sections"
        )


def solve_inflow(rotor: Rotor, vx, vy, air: Atmosphere | None = None, *, omega, v_inf,
                 mach_correction: bool = False, turbine: bool = False, tip_loss=True,
                 reynolds_correction=None, pitch=0.0, quadrature: str = "trapezoid",
                 bracket_points: int = 10, iterations: int = 100,
                 root_finder: str = "auto") -> BEMTSolution:
    """BEMT with a general per-station inflow (vx, vy) (n,) [m/s] (see :mod:`.inflow`).

    ``omega`` [rad/s] and ``v_inf`` [m/s] are used only for power, efficiency and the
    coefficients (for a turbine pass the hub wind speed as v_inf). Options as :func:`solve`.
    """
    if not isinstance(rotor, Rotor):
        raise ValueError(f"rotor must be a proprotor_jax.Rotor, got {type(rotor)}")
    if quadrature not in QUADRATURES:
        raise ValueError(f"quadrature must be one of {QUADRATURES}, got {quadrature!r}")
    cfg = _config(turbine, tip_loss, mach_correction, reynolds_correction, bracket_points,
                  iterations, root_finder)
    n = rotor.num_stations
    for name, val in (("vx", vx), ("vy", vy)):
        if np.shape(val) != (n,):
            raise ValueError(f"{name} must have shape ({n},) like rotor.radii, got {np.shape(val)}")
        arr = as_concrete_array(val, name)
        if arr is not None and not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite (no NaN or inf), got {arr}")
    _check_scalar(omega, "omega")
    _check_scalar(v_inf, "v_inf")
    _check_scalar(pitch, "pitch")
    air = _as_air(air)
    inp = StationInputs(rotor=rotor, vx=jnp.asarray(vx, dtype=jnp.float64),
                        vy=jnp.asarray(vy, dtype=jnp.float64),
                        pitch=jnp.asarray(pitch, dtype=jnp.float64), air=air,
                        mach_factor=jnp.asarray(1.0 if mach_correction else 0.0))
    _check_mach(mach_correction, inp)
    return _solve_core(cfg, quadrature, inp, jnp.asarray(omega, dtype=jnp.float64),
                       jnp.asarray(v_inf, dtype=jnp.float64))


def solve(rotor: Rotor, v_inf, omega, air: Atmosphere | None = None, *,
          mach_correction: bool = False, turbine: bool = False, tip_loss=True,
          reynolds_correction=None, pitch=0.0, quadrature: str = "trapezoid",
          bracket_points: int = 10, iterations: int = 100, root_finder: str = "auto") -> BEMTSolution:
    """Blade element momentum solution of a rotor in uniform axial flow (CCBlade.jl v1.0).

    Args:
        rotor: :class:`~proprotor_jax.Rotor` (stations strictly inside the hub and tip; twist
            from the plane of rotation; ``rotor.precone`` [rad] is applied as CCBlade does:
            vx = V cos(precone), vy = Omega r cos(precone), loads integrated times cos(precone)).
        v_inf: axial free-stream speed [m/s], scalar, finite (0 = hover, < 0 = reverse flow).
        omega: rotation rate [rad/s], scalar, > 0 (a parked rotor: :func:`solve_inflow`
            with vy = 0).
        air: :class:`~proprotor_jax.Atmosphere` (default ISA sea level); density, viscosity
            and speed of sound set q, Re = rho W0 c / mu and M = W0 / c0.
        mach_correction: Prandtl-Glauert cl / sqrt(1 - M^2) on the section Mach number of the
            uninduced speed W0 (sections must be subsonic: ValueError otherwise).
        turbine: CCBlade's wind-turbine convention (mirrored airfoil lookup, signed outputs
            flipped; vx is then the downwind speed).
        tip_loss: True/"prandtl"/"prandtl_tip_hub" (Prandtl tip and hub loss, default),
            "prandtl_tip" (tip only), False/None/"none" (F = 1).
        reynolds_correction: None or :class:`~proprotor_jax.bemt.SkinFriction` (cd scaling).
        pitch: collective pitch [rad] added to the twist.
        quadrature: "trapezoid" (CCBlade's thrusttorque, default) or "segments".
        bracket_points: samples per quadrant in the bracket search (CCBlade.jl v1.0: 10).
        iterations: cap on the refinement iterations after bracketing (the loop stops
            earlier once every station has converged to round-off; typically 4-6 Newton
            steps in JAX, 5-10 Brent steps natively).
        root_finder: "auto" (the native root finder of :mod:`.native` when it is built and
            the rotor has one shared polar, else JAX), "native" (ValueError if unavailable)
            or "jax". Same roots to round-off; derivatives always come from the JAX residual
            by the implicit function theorem.

    Returns:
        :class:`BEMTSolution`. Works under jit, grad (implicit-function derivatives of the
        inflow angle) and vmap; stations without a root are flagged in ``converged``.
    """
    if not isinstance(rotor, Rotor):
        raise ValueError(f"rotor must be a proprotor_jax.Rotor, got {type(rotor)}")
    _check_scalar(v_inf, "v_inf")
    _check_scalar(omega, "omega", positive=True)
    v_inf = jnp.asarray(v_inf, dtype=jnp.float64)
    omega = jnp.asarray(omega, dtype=jnp.float64)
    cc = jnp.cos(rotor.precone)
    vx = v_inf * cc * jnp.ones_like(rotor.radii)
    vy = omega * rotor.radii * cc
    return solve_inflow(rotor, vx, vy, air, omega=omega, v_inf=v_inf,
                        mach_correction=mach_correction, turbine=turbine, tip_loss=tip_loss,
                        reynolds_correction=reynolds_correction, pitch=pitch,
                        quadrature=quadrature, bracket_points=bracket_points,
                        iterations=iterations, root_finder=root_finder)


__all__ = ["BEMTSolution", "solve", "solve_inflow", "integrate_loads", "windturbine_coefficients"]
