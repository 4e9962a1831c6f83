#!/usr/bin/env bash
# The study's vortex-lattice cases, one after the other, each resumable: rerunning this script
# continues every unfinished case from its history.jsonl (a killed run loses at most the
# iteration in flight). Results: experiments/results/<case>/ (result.json, history.jsonl,
# design.png, convergence.png) and a log beside them; case 2 also runs with the augmented
# Lagrangian (experiments/results/case2_auglag/).
#
#   bash experiments/run_uvlm_cases.sh                  # cases 2-6 and case 2 with auglag
#   CASES="case2 case3" bash experiments/run_uvlm_cases.sh
#   RESULTS=/tmp/rerun bash experiments/run_uvlm_cases.sh   # fresh runs elsewhere (timings)
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python}
for case in ${CASES:-case2 case3 case4 case5 case6 case2_auglag}; do
  config=experiments/${case%_auglag}.toml
  method=()
  [[ $case == *_auglag ]] && method=(--method auglag)
  out=${RESULTS:-experiments/results}/$case
  mkdir -p "$out"
  echo "== $case ($config ${method[*]}) $(date -u +%FT%TZ)"
  "$PY" -m proprotor_jax.cli optimize "$config" --out "$out" --resume "${method[@]}" 2>&1 | tee -a "$out/run.log"
  echo "== $case exit ${PIPESTATUS[0]}"
done
