"""What a config edit that does not change the model costs: the set-up time (compilation and
the first evaluation at the initial point) of ``DesignProblem`` for case 1, then the same after
an edit of the description (and, separately, of an optimizer tolerance) in one process.

With JAX's persistent compilation cache left off (``PROPROTOR_JAX_COMPILATION_CACHE=0``, the
default here) every compilation is paid in full; with it on, a recompilation becomes a disk
read plus the tracing and lowering. Prints one JSON line.

    python experiments/benchmarks/config_edit_recompile.py [--case case1] [--cache]
"""

from __future__ import annotations

import argparse
import json
import os
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--case", default="case1")
    parser.add_argument("--cache", action="store_true", help="leave the persistent cache on")
    args = parser.parse_args()
    if not args.cache:
        os.environ["PROPROTOR_JAX_COMPILATION_CACHE"] = "0"
    from proprotor_jax.problem import DesignProblem, case_settings

    settings = case_settings(args.case)
    rows = {}
    for label, s in (("first", settings),
                     ("description edited", settings.replace(description="edited")),
                     ("stationarity_tol edited", settings.replace(stationarity_tol=1e-7))):
        t0 = time.perf_counter()
        prob = DesignProblem(s)
        rows[label] = round(time.perf_counter() - t0, 3)
        assert prob.initial_outputs["efficiency"] > 0
    print(json.dumps({"case": args.case, "persistent_cache": args.cache,
                      "setup_s": rows, "load": os.getloadavg()}))


if __name__ == "__main__":
    main()
