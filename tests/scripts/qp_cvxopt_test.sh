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
# tcss-tool qp: one good answer and the bad-input contract ({"error": ...}, exit 2).
out=$(echo '{"Q":[[1,0],[0,1]],"f":[-2,3],"lb":[0,0],"ub":[1,null]}' | "$tool" qp)
case "$out" in
  *'"status":"optimal"'*'"x":[1.0,0.0]'*) ;;
  *) echo "qp_cvxopt_test: unexpected answer: $out"; exit 1 ;;
esac
for bad in '{"Q":[[1]]' '{"f":[1]}' '{"Q":[[1]],"f":[1,2]}' '{"Q":[[1,0],[0,-1]],"f":[0,0]}' \
           '{"Q":[[1]],"f":[1],"A":[[1]]}' '{"Q":[[1]],"f":[1],"C":[[1,2]],"d":[0]}' \
           '{"Q":[[1]],"f":[NaN]}'; do
  set +e
  out=$(echo "$bad" | "$tool" qp)
  rc=$?
  set -e
  if [ "$rc" != 2 ] || [[ "$out" != '{"error":'* ]]; then
    echo "qp_cvxopt_test: input $bad gave rc=$rc: $out"
    exit 1
  fi
done
echo "tcss-tool qp: good and bad inputs behave"

exec /usr/bin/python3 "$src/tests/scripts/qp_cvxopt_compare.py" "$tool" \
  --count "${QP_COMPARE_COUNT:-10000}" --seed "${QP_COMPARE_SEED:-4242}" --jobs 2
