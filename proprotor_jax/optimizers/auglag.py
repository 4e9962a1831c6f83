"""Augmented-Lagrangian optimizer: multiplier and penalty updates outside, an optax inner
solver (L-BFGS directions, ``optax.scale_by_lbfgs``) with box projection inside.

Merit function (Rockafellar's form for inequalities), with g_eq = 0 and g_in <= 0:

    L_A(x) = f + sum_eq (lam g + rho/2 g^2)
               + sum_in (rho/2) [max(0, lam/rho + g)^2 - (lam/rho)^2]

Its value and gradient are assembled from the problem's own f, g, df, dg (one compiled
function serves both optimizers; nothing new is compiled here). Inner problem: min L_A over
the box [0, 1]^n. Each inner step takes the optax L-BFGS direction on the free variables
(components of variables held at a bound by an outward gradient are zeroed), then a projected
Armijo backtracking step onto the box (optax.projections.projection_box). The L-BFGS memory
is kept across changes of the held set and across outer iterations, and restarted only where
the direction is not a descent direction or a step shows no positive curvature (a fresh
memory's first step takes the last accepted step's length). On case 1 this needs 190
evaluations where restarting the memory at every held-set change and outer iteration needed
692. Outer update: lam_eq += rho g_eq, lam_in = max(0, lam_in + rho g_in); rho grows by
10 when the violation did not fall by a factor of 4.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .common import Progress, kkt_at, make_record
from .result import OptimizationResult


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


# small jitted pieces: eager optax calls would cost far more than the BEMT evaluations
_LBFGS = optax.scale_by_lbfgs(memory_size=20)
_lbfgs_update = jax.jit(_LBFGS.update)


def _minimize_inner(prob, x, lam, rho, is_eq, lower, upper, tol, max_inner, counts, state=None,
                    on_step=None):
    """Projected L-BFGS on L_A over the box; returns (x, L-BFGS state) so that the next outer
    iteration keeps the curvature memory (None: start a fresh one). ``on_step(x)`` is called
    after every accepted step (the resumable checkpoint of a long inner minimization)."""
    lbfgs = _LBFGS
    if state is None:
        state = lbfgs.init(jnp.asarray(x))
    value, grad, _ = _merit(prob, x, lam, rho, is_eq)
    last_step = None
    for _ in range(max_inner):
        pg = np.max(np.abs(_project(x - grad, lower, upper) - x))
        if pg <= tol:
            break
        # variables at a bound whose gradient pushes outward stay there; the memory is kept
        # across changes of this set (resetting it there cost most of the evaluations), and
        # a direction that is no descent direction on the free variables resets it instead
        held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
        g_free = np.where(held, 0.0, grad)
        direction, new_state = _lbfgs_update(jnp.asarray(g_free), state, jnp.asarray(x))
        direction = np.where(held, 0.0, np.asarray(direction))
        if not np.dot(direction, g_free) > 0:
            new_state = lbfgs.init(jnp.asarray(x))
            direction, new_state = _lbfgs_update(jnp.asarray(g_free), new_state, jnp.asarray(x))
            direction = np.where(held, 0.0, np.asarray(direction))
        if int(new_state.count) == 1 and last_step is not None:
            # a fresh memory knows no scale: start from the length of the last accepted step
            direction = direction * (last_step / max(np.linalg.norm(direction), 1e-300))
        state = new_state
        step = 1.0
        for _ls in range(40):
            x_new = _project(x - step * direction, lower, upper)
            v_new, g_new, _ = _merit(prob, x_new, lam, rho, is_eq)
            counts["fev"] += 1
            if v_new <= value + 1e-4 * np.dot(grad, x_new - x):
                break
            step *= 0.5
        counts["inner"] += 1
        if np.array_equal(x_new, x):
            break
        s_vec = x_new - x
        if not np.dot(s_vec, g_new - grad) > 1e-12 * np.linalg.norm(s_vec) * np.linalg.norm(g_new - grad):
            # no positive curvature along the step: the next pair would make the inverse
            # Hessian indefinite, so the memory restarts
            state = lbfgs.init(jnp.asarray(x_new))
        last_step = float(np.linalg.norm(s_vec))
        x, value, grad = x_new, v_new, g_new
        if on_step is not None:
            on_step(x)
    return x, state


def run_auglag(prob, x0, *, max_outer=40, max_inner=300, stationarity_tol=1e-6, feasibility_tol=1e-8,
               rho0=10.0, history=None, progress=True, state=None, t_offset=0.0,
               evaluations_offset=0, checkpoint=None):
    """Minimize with the augmented Lagrangian.

    ``state`` resumes: {"lam", "rho", "outer" (0-based index of the outer iteration to run),
    optionally "prev_violation"}. ``checkpoint`` (an object with ``write(dict)``, e.g.
    history.InnerCheckpoint) receives that state plus x, the evaluation count and the wall
    time after every accepted inner step, so a killed run resumes inside its outer iteration
    (on the vortex lattice one outer iteration can take an hour)."""
    t0 = time.perf_counter() - t_offset
    offset = int(evaluations_offset) - int(prob.num_evaluations)  # counts of this run only
    is_eq = np.asarray([k == "eq" for k in prob.constraint_kinds])
    lower, upper = prob.bounds
    m = len(prob.constraint_names)
    lam = np.zeros(m) if state is None else np.asarray(state["lam"], float)
    rho = rho0 if state is None else float(state["rho"])
    outer_start = 0 if state is None else int(state["outer"])
    x = np.clip(np.asarray(x0, float), lower, upper)
    show = Progress(progress, "auglag")
    counts = {"inner": 0, "fev": 0}
    prev_violation = np.inf if state is None else float(state.get("prev_violation", np.inf))
    memory = None  # L-BFGS state carried from one outer iteration to the next
    converged = False
    message = "maximum outer iterations reached"
    outer = outer_start
    for outer in range(outer_start, outer_start + max_outer):
        inner_tol = max(0.1 * stationarity_tol, 1e-3 / (1 + outer) ** 3)
        on_step = None
        if checkpoint is not None:
            def on_step(x_now, outer=outer, lam=lam, rho=rho, prev=prev_violation):
                checkpoint.write({"outer": outer, "lam": np.asarray(lam).tolist(), "rho": float(rho),
                                  "prev_violation": float(prev), "x": np.asarray(x_now).tolist(),
                                  "function_evaluations": int(prob.num_evaluations) + offset,
                                  "wall_time_s": time.perf_counter() - t0})
        x, memory = _minimize_inner(prob, x, lam, rho, is_eq, lower, upper, inner_tol, max_inner, counts,
                                    state=memory, on_step=on_step)
        _, g, k = kkt_at(prob, x)
        g = np.asarray(g)
        violation = max(np.max(np.abs(g[is_eq]), initial=0.0), np.max(np.maximum(g[~is_eq], 0.0), initial=0.0))
        rec = make_record(prob, outer + 1, x, t0, evaluation_offset=offset,
                          extra={"lam": lam.tolist(), "rho": float(rho),
                                                         "outer": outer + 1, "inner_iterations": counts["inner"]})
        if history is not None:
            history.append(rec)
        show(rec)
        if k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol:
            converged = True
            message = "KKT tolerances met"
            break
        lam = np.where(is_eq, lam + rho * g, np.maximum(0.0, lam + rho * g))
        if violation > 0.25 * prev_violation:
            # the L-BFGS memory is kept: its newest pairs soon carry the merit's new curvature
            # (fewer evaluations on case 1 than restarting it: 190 against 274)
            rho = min(rho * 10.0, 1e10)
        prev_violation = violation
    _, _, k = kkt_at(prob, x)
    ok = k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol
    return OptimizationResult(
        x=x, success=bool(ok), optimizer_success=converged, message=message, kkt=k,
        iterations=outer + 1, function_evaluations=int(prob.num_evaluations) + offset,
        gradient_evaluations=int(prob.num_gradient_evaluations) + offset, wall_time_s=time.perf_counter() - t0,
        history=list(history.records) if history is not None else [], method="auglag",
        active_constraints=k["active_constraints"])
