"""Augmented-Lagrangian optimizer: multiplier and penalty updates outside, an optax inner
solver (L-BFGS directions, ``optax.scale_by_lbfgs``) with box projection inside.

Merit function (Rockafellar's form for inequalities), with g_eq = 0 and g_in <= 0:

    L_A(x) = f + sum_eq (lam g + rho/2 g^2)
               + sum_in (rho/2) [max(0, lam/rho + g)^2 - (lam/rho)^2]

Its value and gradient are assembled from the problem's own f, g, df, dg (one compiled
function serves both optimizers; nothing new is compiled here). Inner problem: min L_A over
the box [0, 1]^n, by projected L-BFGS. Variables at a bound whose gradient pushes outward are
held; the direction is optax's L-BFGS two-loop recursion (``optax.scale_by_lbfgs``) over the
stored secant pairs restricted to the free variables, then a projected Armijo backtracking
step onto the box (``optax.projections.projection_box``). The pairs are the merit's true
(step, gradient change) pairs, kept across changes of the held set and across outer
iterations; a pair without positive curvature is skipped. Restricting true pairs, rather than
storing pairs of the masked gradient, matters: a variable that becomes held makes the masked
gradient jump, and that jump entered the curvature memory as if it were curvature (case 1:
162 evaluations against 190; case 2 on a coarse lattice: 155 against 214, see
experiments/results/case2_auglag/attempt1_masked_lbfgs/). Outer update: lam_eq += rho g_eq,
lam_in = max(0, lam_in + rho g_in); rho grows by 10 when the violation did not fall by a
factor of 4.
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .common import Progress, kkt_at, make_record
from .result import OptimizationResult
from .ties import tie_check_record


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
_MEMORY = 20
_LBFGS = optax.scale_by_lbfgs(memory_size=_MEMORY)
_lbfgs_update = jax.jit(_LBFGS.update)


def _reduced_lbfgs_direction(g_free, free, pairs, x):
    """L-BFGS direction on the free variables: optax's two-loop recursion over the secant
    pairs restricted to the free components.

    ``pairs`` holds the true (s, y) pairs of the merit (full gradients), oldest first. A pair
    restricted to the free variables is an exact secant pair of the free block of the Hessian
    whenever the held variables did not move along it, so the restriction keeps the curvature
    learned before a bound became active (masking the gradient before storing it would mix
    the jump of a newly held component into y). Restricted pairs without positive curvature
    are left out. Returns (direction, number of pairs used)."""
    usable = []
    for s, y in pairs:
        s_f, y_f = s * free, y * free
        sy = float(np.dot(s_f, y_f))
        if sy > 1e-10 * np.linalg.norm(s_f) * np.linalg.norm(y_f):
            usable.append((s_f, y_f, 1.0 / sy))
    usable = usable[-_MEMORY:]
    k = len(usable)
    n = x.size
    s_mem, y_mem, w_mem = np.zeros((_MEMORY, n)), np.zeros((_MEMORY, n)), np.zeros(_MEMORY)
    for i, (s_f, y_f, w) in enumerate(usable[:-1]):
        s_mem[i], y_mem[i], w_mem[i] = s_f, y_f, w
    # optax inserts the pair (x - state.params, g - state.updates) at slot count - 1 and then
    # runs the recursion, newest pair first: hand it the newest restricted pair that way
    s_new, y_new = (usable[-1][0], usable[-1][1]) if k else (np.zeros(n), np.zeros(n))
    state = optax.ScaleByLBFGSState(
        count=jnp.asarray(k, dtype=jnp.int32), params=jnp.asarray(x - s_new),
        updates=jnp.asarray(g_free - y_new), diff_params_memory=jnp.asarray(s_mem),
        diff_updates_memory=jnp.asarray(y_mem), weights_memory=jnp.asarray(w_mem))
    direction, _ = _lbfgs_update(jnp.asarray(g_free), state, jnp.asarray(x))
    return np.where(free, np.asarray(direction), 0.0), k


def _minimize_inner(prob, x, lam, rho, is_eq, lower, upper, tol, max_inner, counts, state=None,
                    on_step=None, report=None):
    """Projected L-BFGS on L_A over the box; returns (x, secant pairs) so that the next outer
    iteration keeps the curvature memory (``state`` None: start with none). ``on_step(x)`` is
    called after every accepted step (the resumable checkpoint of a long inner
    minimization); ``report(value, pg)`` before every step (progress of a long one)."""
    pairs = [] if state is None else list(state)
    value, grad, _ = _merit(prob, x, lam, rho, is_eq)
    last_step = None
    for _ in range(max_inner):
        pg = np.max(np.abs(_project(x - grad, lower, upper) - x))
        if report is not None:
            report(value, pg)
        if pg <= tol:
            break
        # variables at a bound whose gradient pushes outward stay there
        held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
        free = ~held
        g_free = np.where(held, 0.0, grad)
        direction, used = _reduced_lbfgs_direction(g_free, free, pairs, x)
        if not np.dot(direction, g_free) > 0:
            # no descent direction from the memory (positive pairs rule it out, round-off
            # does not): forget the memory
            pairs = []
            direction, used = _reduced_lbfgs_direction(g_free, free, pairs, x)
        if used == 0 and last_step is not None:
            # without curvature pairs the step has no scale: take the last accepted step's
            # length (optax's first-step rule, a step of at most 1, applies only at the start)
            direction = direction * (last_step / max(np.linalg.norm(direction), 1e-300))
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
        s_vec, y_vec = x_new - x, g_new - grad
        # a pair without positive curvature would make the inverse Hessian indefinite: skip it
        if np.dot(s_vec, y_vec) > 1e-12 * np.linalg.norm(s_vec) * np.linalg.norm(y_vec):
            pairs = (pairs + [(s_vec, y_vec)])[-4 * _MEMORY:]
        last_step = float(np.linalg.norm(s_vec))
        x, value, grad = x_new, v_new, g_new
        if on_step is not None:
            on_step(x)
    return x, pairs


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
    memory = None  # L-BFGS secant pairs carried from one outer iteration to the next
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
        report = None
        if progress:
            def report(value, pg, outer=outer, inner_start=counts["inner"], tol=inner_tol):
                # every 10th inner step: an outer iteration on the vortex lattice takes an hour
                done = counts["inner"] - inner_start
                if done % 10 == 0 and done > 0:
                    print(f"[auglag]   outer {outer + 1} inner {done:4d}: merit {value:.10f}, projected "
                          f"gradient {pg:.2e} (tolerance {tol:.1e}), evaluations "
                          f"{int(prob.num_evaluations) + offset}", file=sys.stderr, flush=True)
        x, memory = _minimize_inner(prob, x, lam, rho, is_eq, lower, upper, inner_tol, max_inner, counts,
                                    state=memory, on_step=on_step, report=report)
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
    # control points tied on bounds (PCHIP's kinks): settled by the one-sided check, as in SLSQP
    k = dict(k)
    k["tie_check"] = tie_check_record(prob, x, k, stationarity_tol) if ok else None
    if ok and k["tie_check"] is not None and not k["tie_check"]["passed"]:
        ok = False
        message += "; a tie on the bounds fails the one-sided check"
    return OptimizationResult(
        x=x, success=bool(ok), optimizer_success=converged, message=message, kkt=k,
        iterations=outer + 1, function_evaluations=int(prob.num_evaluations) + offset,
        gradient_evaluations=int(prob.num_gradient_evaluations) + offset, wall_time_s=time.perf_counter() - t0,
        history=list(history.records) if history is not None else [], method="auglag",
        active_constraints=k["active_constraints"])
