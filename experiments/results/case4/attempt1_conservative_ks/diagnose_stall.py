"""Case 4 stall diagnosis: KKT measures at record 64 with the plain gradient and with the
nearly tied chord control points 1-3 nudged inward (two orderings). Run from the repository
root: python experiments/results/case4/attempt1_conservative_ks/diagnose_stall.py"""
import json
import pathlib

import numpy as np

from proprotor_jax.problem import DesignProblem
from proprotor_jax.optimizers.kkt import kkt_measures
prob = DesignProblem.from_case("case4")
R=[json.loads(l) for l in open(pathlib.Path(__file__).with_name('history.jsonl'))]
x = np.array(R[63]["x"]); print("record", R[63]["iteration"], x.round(4).tolist())
lo, up = prob.bounds
for label, z in [("at the tie", x), ("cps 1-3 nudged inward (3,2,1)e-8", x - np.r_[0, 3e-8, 2e-8, 1e-8, np.zeros(9)]),
                 ("cps 1-3 nudged inward (1,2,3)e-8", x - np.r_[0, 1e-8, 2e-8, 3e-8, np.zeros(9)])]:
    f, g, df, dg = prob.objective_and_constraints(z)
    k = kkt_measures(z, df, g, dg, prob.constraint_kinds, lo, up, active_tol=1e-6)
    print(f"{label}: stationarity {k['stationarity']:.3e}, g {np.round(g,5).tolist()}, lam {np.round(k['multipliers'],5).tolist()}", flush=True)
    print("   df[0:7]", np.round(df[:7], 5).tolist(), " dg_chordKS[0:7]", np.round(dg[1][:7], 4).tolist(), flush=True)
