"""First-order optimality (KKT) measures for box-bounded, constrained problems.

Problem form (api.md): minimize f(x) subject to g_eq(x) = 0, g_in(x) <= 0, lower <= x <= upper.
Lagrangian L = f + lambda . g - mu_lo . (x - lower) + mu_up . (x - upper), with lambda_in >= 0,
mu >= 0. Multipliers are estimated by a bounded linear least-squares fit of the stationarity
condition over the equality constraints, the (nearly) active inequalities and the (nearly)
active bounds, so the same measure serves every optimizer:

* stationarity: inf-norm of grad f + J^T lambda - mu_lo + mu_up at those multipliers;
* feasibility: max of |g_eq|, max(g_in, 0) and the bound violation;
* complementarity: max |lambda_i g_i| over the inequalities.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import lsq_linear


def kkt_measures(x, df, g, dg, kinds, lower, upper, active_tol=1e-6):
    """Multipliers and the three KKT measures at x.

    Args:
        x: (n,) point; df: (n,) objective gradient; g: (m,) constraint values; dg: (m, n);
        kinds: m strings "eq" / "ineq"; lower, upper: (n,) bounds.
        active_tol: an inequality with g >= -active_tol, or a variable within active_tol of a
            bound, may carry a multiplier.
    Returns:
        dict with stationarity, feasibility, complementarity (floats), multipliers (m,),
        bound_multipliers (n,: positive at an active upper bound, negative at an active lower
        bound), active_constraints (names are added by the caller), active_bounds.
    """
    x = np.asarray(x, float)
    df = np.asarray(df, float)
    g = np.atleast_1d(np.asarray(g, float))
    dg = np.asarray(dg, float).reshape(len(g), len(x))
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    is_eq = np.array([k == "eq" for k in kinds], dtype=bool)
    usable = is_eq | (g >= -active_tol)
    at_lo = x <= lower + active_tol
    at_up = x >= upper - active_tol
    cols, lb, ub, owner = [], [], [], []
    for i in np.flatnonzero(usable):
        cols.append(dg[i])
        lb.append(-np.inf if is_eq[i] else 0.0)
        ub.append(np.inf)
        owner.append(("g", i))
    n = len(x)
    for j in np.flatnonzero(at_lo):
        e = np.zeros(n)
        e[j] = -1.0
        cols.append(e)
        lb.append(0.0)
        ub.append(np.inf)
        owner.append(("lo", j))
    for j in np.flatnonzero(at_up & ~at_lo):
        e = np.zeros(n)
        e[j] = 1.0
        cols.append(e)
        lb.append(0.0)
        ub.append(np.inf)
        owner.append(("up", j))
    lam = np.zeros(len(g))
    bound_mult = np.zeros(n)
    if cols:
        A = np.array(cols).T  # (n, k)
        sol = lsq_linear(A, -df, bounds=(np.array(lb), np.array(ub)), method="bvls", tol=1e-15)
        coef = sol.x
        residual = df + A @ coef
        for c, (kind, i) in zip(coef, owner):
            if kind == "g":
                lam[i] = c
            elif kind == "lo":
                bound_mult[i] = -c
            else:
                bound_mult[i] = c
    else:
        residual = df
    violation = np.concatenate([
        np.abs(g[is_eq]),
        np.maximum(g[~is_eq], 0.0),
        np.maximum(lower - x, 0.0),
        np.maximum(x - upper, 0.0),
        [0.0],
    ])
    comp = np.abs(lam[~is_eq] * g[~is_eq])
    return {
        "stationarity": float(np.max(np.abs(residual))),
        "feasibility": float(np.max(violation)),
        "complementarity": float(np.max(comp)) if comp.size else 0.0,
        "multipliers": lam.tolist(),
        "bound_multipliers": bound_mult.tolist(),
        "active_constraint_mask": (is_eq | ((g >= -active_tol) & (lam > 0))).tolist(),
        "active_bounds": {"lower": np.flatnonzero(at_lo).tolist(), "upper": np.flatnonzero(at_up).tolist()},
    }
