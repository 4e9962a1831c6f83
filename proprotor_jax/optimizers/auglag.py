"""Augmented-Lagrangian optimizer: multiplier and penalty updates outside, an optax inner
solver (L-BFGS with a zoom line search) with box projection inside.

Merit function (Rockafellar's form for inequalities), with g_eq = 0 and g_in <= 0:

    L_A(x) = f + sum_eq (lam g + rho/2 g^2)
               + sum_in (rho/2) [max(0, lam/rho + g)^2 - (lam/rho)^2]

Inner problem: min L_A over the box [0, 1]^n. Each inner step takes the optax L-BFGS direction
on the free variables (components of variables held at a bound by an outward gradient are
zeroed), then projects onto the box (optax.projections.projection_box); the L-BFGS memory is
reset whenever the set of held variables changes. Outer update: lam_eq += rho g_eq,
lam_in = max(0, lam_in + rho g_in); rho grows by 10 when the violation did not fall by 4.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .common import Progress, kkt_at, make_record
from .result import OptimizationResult


def _merit(prob, is_eq):
    def merit(x, lam, rho):
        f, g = prob.traced_objective_and_constraints(x)
        eq_term = lam * g + 0.5 * rho * g**2
        in_term = 0.5 * rho * (jnp.maximum(0.0, lam / rho + g) ** 2 - (lam / rho) ** 2)
        return f + jnp.sum(jnp.where(is_eq, eq_term, in_term))

    return merit


def run_auglag(prob, x0, *, max_outer=30, max_inner=200, stationarity_tol=1e-6, feasibility_tol=1e-8,
               rho0=10.0, history=None, progress=True, state=None, t_offset=0.0):
    """Minimize with the augmented Lagrangian. ``state`` resumes (lam, rho, outer iteration)."""
    t0 = time.perf_counter() - t_offset
    is_eq = jnp.asarray([k == "eq" for k in prob.constraint_kinds])
    lower, upper = (jnp.asarray(b) for b in prob.bounds)
    merit = _merit(prob, is_eq)
    value_and_grad = jax.value_and_grad(merit)
    solver = optax.lbfgs(memory_size=20, linesearch=optax.scale_by_zoom_linesearch(max_linesearch_steps=30))

    @jax.jit
    def inner_step(x, opt_state, lam, rho):
        value, grad = value_and_grad(x, lam, rho)
        held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
        grad_free = jnp.where(held, 0.0, grad)
        fn = lambda z: merit(z, lam, rho)
        updates, opt_state = solver.update(grad_free, opt_state, x, value=value, grad=grad_free, value_fn=fn)
        x_new = optax.projections.projection_box(optax.apply_updates(x, updates), lower, upper)
        # projected-gradient measure of the inner problem at x
        pg = jnp.max(jnp.abs(optax.projections.projection_box(x - grad, lower, upper) - x))
        return x_new, opt_state, value, pg, held

    m = len(prob.constraint_names)
    lam = jnp.zeros(m) if state is None else jnp.asarray(state["lam"])
    rho = rho0 if state is None else float(state["rho"])
    outer_start = 0 if state is None else int(state["outer"])
    x = jnp.asarray(x0, dtype=jnp.float64)
    show = Progress(progress, "auglag")
    inner_total = 0
    prev_violation = np.inf
    k = None
    converged = False
    message = "maximum outer iterations reached"
    for outer in range(outer_start, outer_start + max_outer):
        inner_tol = max(0.1 * stationarity_tol, 1e-3 / (1 + outer) ** 3)
        opt_state = solver.init(x)
        held_prev = None
        for _ in range(max_inner):
            x_new, opt_state_new, _, pg, held = inner_step(x, opt_state, lam, float(rho))
            inner_total += 1
            if float(pg) <= inner_tol:
                break
            held_np = np.asarray(held)
            if held_prev is not None and not np.array_equal(held_np, held_prev):
                opt_state_new = solver.init(x_new)  # the free subspace changed: restart memory
            held_prev = held_np
            x, opt_state = x_new, opt_state_new
        xn = np.asarray(x)
        f, g, k = kkt_at(prob, xn)
        g = np.asarray(g)
        is_eq_np = np.asarray(is_eq)
        violation = max(np.max(np.abs(g[is_eq_np]), initial=0.0), np.max(np.maximum(g[~is_eq_np], 0.0), initial=0.0))
        rec = make_record(prob, outer + 1, xn, t0,
                          extra={"lam": np.asarray(lam).tolist(), "rho": float(rho), "outer": outer + 1,
                                 "inner_iterations": inner_total})
        if history is not None:
            history.append(rec)
        show(rec)
        if k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol:
            converged = True
            message = "KKT tolerances met"
            break
        lam = jnp.where(is_eq, lam + rho * jnp.asarray(g), jnp.maximum(0.0, lam + rho * jnp.asarray(g)))
        if violation > 0.25 * prev_violation:
            rho = min(rho * 10.0, 1e10)
        prev_violation = violation
    xn = np.asarray(x)
    _, _, k = kkt_at(prob, xn)
    ok = k["stationarity"] <= stationarity_tol and k["feasibility"] <= feasibility_tol
    return OptimizationResult(
        x=xn, success=bool(ok), optimizer_success=converged, message=message, kkt=k,
        iterations=outer + 1, function_evaluations=int(prob.num_evaluations) + inner_total,
        gradient_evaluations=int(prob.num_gradient_evaluations) + inner_total,
        wall_time_s=time.perf_counter() - t0,
        history=list(history.records) if history is not None else [], method="auglag",
        active_constraints=k["active_constraints"])
