#!/bin/bash
# The QP solver against cvxopt.solvers.qp on 10,000 seeded random instances (feasible,
# degenerate and infeasible); see tests/scripts/qp_cvxopt_compare.py for the checks.
# Usage (ctest): bash qp_cvxopt_test.sh SOURCE_DIR BUILD_DIR
set -euo pipefail
src=${1:?source dir}
build=${2:?build dir}
tool="$build/bin/tcss-tool"
[ -x "$tool" ] || { echo "qp_cvxopt_test: $tool not built"; exit 1; }
if ! /usr/bin/python3 -c 'import cvxopt, numpy' 2>/dev/null; then
  echo "qp_cvxopt_test: /usr/bin/python3 lacks cvxopt or numpy (scripts/deps.sh installs them)"
  exit 1
fi
exec /usr/bin/python3 "$src/tests/scripts/qp_cvxopt_compare.py" "$tool" \
  --count "${QP_COMPARE_COUNT:-10000}" --seed "${QP_COMPARE_SEED:-4242}" --jobs 2
