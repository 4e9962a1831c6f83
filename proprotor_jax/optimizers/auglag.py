"""Augmented-Lagrangian optimizer: multiplier and penalty updates outside, a projected L-BFGS
inner solver inside.

Merit function (Rockafellar's form for inequalities), with g_eq = 0 and g_in <= 0:

    L_A(x) = f + sum_eq (lam g + rho/2 g^2)
               + sum_in (rho/2) [max(0, lam/rho + g)^2 - (lam/rho)^2]

Its value and gradient are assembled from the problem's own f, g, df, dg (one compiled
function serves both optimizers; nothing new is compiled here). Inner problem: min L_A over
the box, by projected L-BFGS. Variables at a bound whose gradient pushes outward are held;
the direction is L-BFGS's two-loop recursion (:func:`two_loop_direction`) over the stored
secant pairs restricted to the free variables, then a projected Armijo backtracking step onto
the box (``optax.projections.projection_box``). The pairs are the merit's true (step,
gradient change) pairs, kept across changes of the held set and across outer iterations; a
pair without positive curvature is skipped. Restricting true pairs, rather than storing pairs
of the masked gradient, keeps the jump of a newly held component's gradient out of the
curvature memory. Outer update: lam_eq += rho g_eq, lam_in = max(0, lam_in + rho g_in); rho
grows by 10 (at most to 1e10) when the violation did not fall by a factor of 4; the L-BFGS
memory is kept across the update (its newest pairs soon carry the merit's new curvature).
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .common import Recorder, kkt_at, max_violation
from .options import AugmentedLagrangian
from .result import OptimizationResult, result_code
from .resume import Start
from .ties import tie_check_record

#: secant pairs the two-loop recursion uses (the newest usable ones)
MEMORY = 20


def _merit(prob, x, lam, rho, is_eq):
    f, g, df, dg = prob.objective_and_constraints(x, gradients=True)
    shifted = np.where(is_eq, lam + rho * g, np.maximum(0.0, lam + rho * g))
    value = f + np.sum(np.where(is_eq, lam * g + 0.5 * rho * g**2,
                                0.5 * rho * (np.maximum(0.0, lam / rho + g) ** 2 - (lam / rho) ** 2)))
    grad = df + shifted @ dg
    return float(value), grad, g


_project_box = jax.jit(optax.projections.projection_box)


def _project(x, lower, upper):
    return np.asarray(_project_box(jnp.asarray(x), lower, upper))


def two_loop_direction(g, pairs):
    """H g, with H L-BFGS's inverse-Hessian approximation from the secant pairs ``pairs``.

    Nocedal & Wright (2006), Algorithm 7.4: H is the BFGS inverse update of H0 = gamma I by
    each pair (s, y), oldest first, each with s.y > 0; gamma = s.y / y.y of the newest pair
    (their eq. 7.20), or, without pairs, min(1, 1 / |g|) (a first step of length at most 1,
    the rule of ``optax.scale_by_lbfgs``).

    Args:
        g: (n,) vector (the gradient); pairs: sequence of ((n,), (n,)) arrays (s, y).
    Returns:
        (n,) array H g.
    """
    q = np.array(g, dtype=float)
    alphas = []
    for s, y in reversed(pairs):
        a = np.dot(s, q) / np.dot(s, y)
        q -= a * y
        alphas.append(a)
    if pairs:
        s, y = pairs[-1]
        gamma = np.dot(s, y) / np.dot(y, y)
    else:
        norm = np.linalg.norm(q)
        gamma = 1.0 if norm <= 1.0 else 1.0 / norm
    r = gamma * q
    for (s, y), a in zip(pairs, reversed(alphas)):
        r += (a - np.dot(y, r) / np.dot(s, y)) * s
    return r


def _reduced_lbfgs_direction(g_free, free, pairs):
    """L-BFGS direction on the free variables: the two-loop recursion over the secant pairs
    restricted to the free components.

    ``pairs`` holds the true (s, y) pairs of the merit (full gradients), oldest first. A pair
    restricted to the free variables is an exact secant pair of the free block of the Hessian
    whenever the held variables did not move along it, so the restriction keeps the curvature
    learned before a bound became active (masking the gradient before storing it would mix
    the jump of a newly held component into y). Restricted pairs without positive curvature
    are left out; the newest MEMORY usable ones are used. Returns (direction, pairs used)."""
    usable = []
    for s, y in pairs:
        s_f, y_f = s * free, y * free
        sy = float(np.dot(s_f, y_f))
        if sy > 1e-10 * np.linalg.norm(s_f) * np.linalg.norm(y_f):
            usable.append((s_f, y_f))
    usable = usable[-MEMORY:]
    return np.where(free, two_loop_direction(g_free, usable), 0.0), len(usable)


def _armijo_step(prob, x, value, grad, direction, lam, rho, is_eq, lower, upper, counts):
    """Projected backtracking along -direction from x (step 1, halved up to 40 times) until
    the Armijo condition with constant 1e-4 holds; (x_new, merit value, merit gradient)."""
    step = 1.0
    for _ in range(40):
        x_new = _project(x - step * direction, lower, upper)
        v_new, g_new, _ = _merit(prob, x_new, lam, rho, is_eq)
        counts["fev"] += 1
        if v_new <= value + 1e-4 * np.dot(grad, x_new - x):
            break
        step *= 0.5
    return x_new, v_new, g_new


def _inner_direction(grad, x, lower, upper, pairs, last_step):
    """(direction, pairs): the projected L-BFGS direction at x with the variables held that
    sit at a bound with the gradient pushing outward. Without a descent direction from the
    memory (positive pairs rule it out, round-off does not) the memory is forgotten; without
    curvature pairs the direction takes the last accepted step's length (``last_step``; the
    first-step rule of a step of at most 1 applies only at the start)."""
    held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
    free = ~held
    g_free = np.where(held, 0.0, grad)
    direction, used = _reduced_lbfgs_direction(g_free, free, pairs)
    if not np.dot(direction, g_free) > 0:
        pairs = []
        direction, used = _reduced_lbfgs_direction(g_free, free, pairs)
    if used == 0 and last_step is not None:
        direction = direction * (last_step / max(np.linalg.norm(direction), 1e-300))
    return direction, pairs


def _minimize_inner(prob, x, lam, rho, is_eq, bounds, tol, max_inner, counts, pairs=(),
                    on_step=None, report=None):
    """Projected L-BFGS on L_A over the box ``bounds`` = (lower, upper) until the projected
    gradient's inf-norm is at most ``tol`` or ``max_inner`` steps; returns (x, secant pairs)
    so that the next outer iteration keeps the curvature memory. ``on_step(x)`` is called
    after every accepted step (the resumable checkpoint of a long inner minimization);
    ``report(value, pg)`` before every step (progress of a long one)."""
    lower, upper = bounds
    pairs = list(pairs)
    value, grad, _ = _merit(prob, x, lam, rho, is_eq)
    last_step = None
    for _ in range(max_inner):
        pg = np.max(np.abs(_project(x - grad, lower, upper) - x))
        if report is not None:
            report(value, pg)
        if pg <= tol:
            break
        direction, pairs = _inner_direction(grad, x, lower, upper, pairs, last_step)
        x_new, v_new, g_new = _armijo_step(prob, x, value, grad, direction, lam, rho, is_eq,
                                           lower, upper, counts)
        counts["inner"] += 1
        if np.array_equal(x_new, x):
            break
        s_vec, y_vec = x_new - x, g_new - grad
        # a pair without positive curvature would make the inverse Hessian indefinite: skip it
        if np.dot(s_vec, y_vec) > 1e-12 * np.linalg.norm(s_vec) * np.linalg.norm(y_vec):
            pairs = (pairs + [(s_vec, y_vec)])[-4 * MEMORY:]
        last_step = float(np.linalg.norm(s_vec))
        x, value, grad = x_new, v_new, g_new
        if on_step is not None:
            on_step(x)
    return x, pairs


def run_auglag(prob, options: AugmentedLagrangian, start: Start, *, history=None, progress=True,
               checkpoint=None) -> OptimizationResult:
    """Minimize ``prob`` (an OptimizationProblem) with the augmented Lagrangian from ``start``.

    ``options``: the :class:`~proprotor_jax.optimizers.options.AugmentedLagrangian` object.
    ``start``: :class:`~proprotor_jax.optimizers.resume.Start`; its ``auglag_state``
    ({"lam", "rho", "outer" (0-based index of the outer iteration to run), optionally
    "prev_violation"}) resumes. ``checkpoint`` (an object with ``write(dict)``, e.g.
    history.InnerCheckpoint) receives that state plus x, the evaluation count and the wall
    time after every accepted inner step, so that a killed run resumes inside its outer
    iteration. ``history``: a HistoryWriter (or None), one record per outer iteration.
    """
    rec = Recorder(prob, time.perf_counter() - start.wall_time_s,
                   int(start.evaluations) - int(prob.num_evaluations), "auglag", progress)
    is_eq = np.asarray([k == "eq" for k in prob.constraint_kinds])
    bounds = prob.bounds
    state = start.auglag_state
    lam = np.zeros(len(prob.constraint_names)) if state is None else np.asarray(state["lam"], float)
    rho = options.rho0 if state is None else float(state["rho"])
    prev_violation = np.inf if state is None else float(state.get("prev_violation", np.inf))
    outer_start = 0 if state is None else int(state["outer"])
    x = np.clip(np.asarray(start.x, float), *bounds)
    counts = {"inner": 0, "fev": 0}
    memory = []  # L-BFGS secant pairs carried from one outer iteration to the next
    converged, outer = False, outer_start
    for outer in range(outer_start, outer_start + options.maxiter):
        inner_tol = max(0.1 * options.stationarity_tol, 1e-3 / (1 + outer) ** 3)
        x, memory = _minimize_inner(
            prob, x, lam, rho, is_eq, bounds, inner_tol, options.max_inner, counts, memory,
            on_step=_checkpointer(checkpoint, rec, outer, lam, rho, prev_violation),
            report=_inner_reporter(rec, outer, counts, inner_tol) if progress else None)
        _, g, k = kkt_at(prob, x)
        violation = max_violation(prob.constraint_kinds, g)
        record = rec.record(x, outer + 1, extra={"lam": lam.tolist(), "rho": float(rho), "outer": outer + 1,
                                                 "inner_iterations": counts["inner"]})
        if history is not None:
            history.append(record)
        rec.show(record)
        if k["stationarity"] <= options.stationarity_tol and k["feasibility"] <= options.feasibility_tol:
            converged = True
            break
        lam = np.where(is_eq, lam + rho * np.asarray(g), np.maximum(0.0, lam + rho * np.asarray(g)))
        if violation > 0.25 * prev_violation:
            rho = min(rho * 10.0, 1e10)
        prev_violation = violation
    return _auglag_result(prob, options, x, converged, outer + 1, rec, history)


def _checkpointer(checkpoint, rec, outer, lam, rho, prev_violation):
    """The inner minimization's ``on_step``: the resumable state written to ``checkpoint``
    after each accepted inner step (None without a checkpoint)."""
    if checkpoint is None:
        return None

    def on_step(x_now):
        checkpoint.write({"outer": outer, "lam": np.asarray(lam).tolist(), "rho": float(rho),
                          "prev_violation": float(prev_violation), "x": np.asarray(x_now).tolist(),
                          "function_evaluations": rec.evaluations()[0], "wall_time_s": rec.elapsed()})
    return on_step


def _inner_reporter(rec, outer, counts, tol):
    """The inner minimization's ``report``: a progress line every 10th inner step (one outer
    iteration on the vortex lattice is long)."""
    inner_start = counts["inner"]

    def report(value, pg):
        done = counts["inner"] - inner_start
        if done % 10 == 0 and done > 0:
            print(f"[auglag]   outer {outer + 1} inner {done:4d}: merit {value:.10f}, projected "
                  f"gradient {pg:.2e} (tolerance {tol:.1e}), evaluations {rec.evaluations()[0]}",
                  file=sys.stderr, flush=True)
    return report


def _auglag_result(prob, options, x, converged, iterations, rec, history) -> OptimizationResult:
    """The OptimizationResult at x with fresh KKT measures; ties of control points on bounds
    (PCHIP's kinks) settled by the one-sided check, as in SLSQP."""
    _, _, k = kkt_at(prob, x)
    stationary = k["stationarity"] <= options.stationarity_tol
    feasible = k["feasibility"] <= options.feasibility_tol
    k = dict(k)
    k["tie_check"] = tie_check_record(prob, x, k, options.stationarity_tol) if stationary and feasible else None
    tie_ok = k["tie_check"] is None or k["tie_check"]["passed"]
    message = "KKT tolerances met" if converged else "maximum outer iterations reached"
    if not tie_ok:
        message += "; a tie on the bounds fails the one-sided check"
    fev, gev = rec.evaluations()
    return OptimizationResult(
        x=x, success=bool(stationary and feasible and tie_ok), optimizer_success=converged,
        result=result_code(optimizer_ok=converged, stationary=stationary, feasible=feasible,
                           tie_check_passed=tie_ok, iteration_limit=not converged),
        message=message, kkt=k, iterations=iterations, function_evaluations=fev,
        gradient_evaluations=gev, wall_time_s=rec.elapsed(),
        history=list(history.records) if history is not None else [], method="auglag",
        active_constraints=k["active_constraints"])
