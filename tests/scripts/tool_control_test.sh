#!/usr/bin/env bash
# tcss-tool danger / retraj / nullspace on good and bad input. Usage: SRC_DIR BUILD_DIR
set -euo pipefail
TOOL="$2/bin/tcss-tool"
PY=/usr/bin/python3
fail() { echo "FAIL: $*" >&2; exit 1; }

# run CMD JSON EXPECTED_EXIT -> stdout in $OUT
run() {
  set +e
  OUT=$(printf '%s' "$2" | "$TOOL" "$1")
  local rc=$?
  set -e
  [ "$rc" -eq "$3" ] || fail "$1 exit $rc (expected $3) for input $2: $OUT"
}

check() {  # check JSON PYTHON_EXPR
  printf '%s' "$1" | "$PY" -c "import json,sys,math; d=json.load(sys.stdin); assert $2, d" ||
    fail "check '$2' on $1"
}

# --- danger ---------------------------------------------------------------------------------
run danger '{"k1": 1.0, "links": [{"r_start": [0,0,0], "r_end": [1,0,0], "v_start": [0,0,0], "v_end": [0,0,0]}], "obstacles": [[0.5, 0, 0.2], [0.5, 0, -0.2]]}' 0
check "$OUT" "abs(d['links'][0]['cdf'][0] - 2*math.asinh(0.5/0.2)) < 1e-9"
check "$OUT" "d['links'][0]['gradient'][0][2] < 0 and d['links'][0]['gradient'][1][2] > 0"
check "$OUT" "len(d['links'][0]['force']) == 3 and abs(d['links'][0]['cdf_max'] - d['links'][0]['cdf'][0]) < 1e-12"
run danger '{"k1": 0.5, "links": [], "obstacles": []}' 0
check "$OUT" "d['links'] == []"
run danger '{"k1": 0.5, "links": [{"r_start": [0,0,0], "r_end": [0.3,0,0], "v_start": [0,0,0], "v_end": [0,1,0]}], "obstacles": [[0.1,0,0]]}' 0
check "$OUT" "all(math.isfinite(x) for x in d['links'][0]['gradient'][0]) and d['links'][0]['clamped'][0]"
run danger '{"k1": 0.5, "links": [{"r_start": [0,0], "r_end": [0.3,0,0], "v_start": [0,0,0], "v_end": [0,0,0]}], "obstacles": []}' 2
check "$OUT" "'r_start' in d['error']"
run danger '{"k1": 0.5, "links": [{"r_start": [0,0,0], "v_start": [0,0,0], "v_end": [0,0,0]}], "obstacles": []}' 2
check "$OUT" "'r_end' in d['error']"
run danger '{"k1": 2, "links": [], "obstacles": []}' 2
run danger '{"k1": 0.5, "links": [], "obstacles": [[0, NaN, 0]]}' 2
run danger '{"k1": 0.5, "links": [], "obstacles": [[0, "x", 0]]}' 2
run danger 'not json' 2
check "$OUT" "'JSON' in d['error']"

# --- retraj ---------------------------------------------------------------------------------
run retraj '{"p_i": 0, "v_i": 0, "p_f": 1, "v_f": 0, "a_max": 1, "v_max": 0.5, "dt": 0.004}' 0
check "$OUT" "d['profile'] == 'over-critical' and d['shape'] == 'trapezoidal' and abs(d['duration_s'] - 2.5) < 1e-12"
check "$OUT" "d['samples'][0][0] == 0 and abs(d['samples'][-1][0] - 2.5) < 1e-12 and abs(d['samples'][-1][1] - 1) < 1e-9"
check "$OUT" "all(abs(s[2]) <= 0.5 + 1e-12 and abs(s[3]) <= 1 for s in d['samples'])"
check "$OUT" "all(abs(b[0] - a[0] - 0.004) < 1e-9 for a, b in zip(d['samples'][:-2], d['samples'][1:-1]))"
run retraj '{"p_i": 0, "v_i": 0, "p_f": 0.5, "v_f": 1, "a_max": 1, "v_max": 2, "dt": 0.1}' 0
check "$OUT" "d['profile'] == 'critical' and abs(d['duration_s'] - 1) < 1e-12"
run retraj '{"p_i": 0, "v_i": 2, "p_f": 0.5, "v_f": 0, "a_max": 1, "v_max": 3, "dt": 0.01}' 0
check "$OUT" "d['profile'] == 'under-critical' and abs(d['samples'][-1][1] - 0.5) < 1e-9"
run retraj '{"p_i": 0, "v_i": 0, "p_f": 1, "v_f": 0, "a_max": 0, "v_max": 1, "dt": 0.01}' 2
run retraj '{"p_i": 0, "v_i": 0, "p_f": 1, "v_f": 2, "a_max": 1, "v_max": 1, "dt": 0.01}' 2
run retraj '{"p_i": 0, "v_i": 0, "p_f": 1, "v_f": 0, "a_max": 1, "v_max": 1}' 2
check "$OUT" "'dt' in d['error']"
run retraj '{"p_i": 0, "v_i": 0, "p_f": 1e9, "v_f": 0, "a_max": 1, "v_max": 1, "dt": 1e-6}' 2

# --- nullspace ------------------------------------------------------------------------------
run nullspace '{"J": [[1,0,0],[0,1,0]], "cs": [1,0], "qdot_ev": [1,2,3]}' 0
check "$OUT" "d['N'] == [[0,0,0],[0,1,0],[0,0,1]] and d['qdot_ev_cs'] == [0,2,3]"
run nullspace '{"J": [[1,2,3,4,5,6,7],[0,1,0,1,0,1,0],[2,0,1,0,3,0,1]], "cs": [1,1,0], "qdot_ev": [1,1,1,1,1,1,1]}' 0
check "$OUT" "(lambda N: all(abs(sum(N[i][k]*N[k][j] for k in range(7)) - N[i][j]) < 1e-9 for i in range(7) for j in range(7)))(d['N'])"
check "$OUT" "abs(sum(a*b for a, b in zip([1,2,3,4,5,6,7], d['qdot_ev_cs']))) < 1e-9"
run nullspace '{"J": [[1,0],[0,1]], "cs": [1], "qdot_ev": [1,2]}' 2
run nullspace '{"J": [[1,0],[0,1]], "cs": [1,2], "qdot_ev": [1,2]}' 2
run nullspace '{"J": [[1,0],[0,1]], "cs": [1,0], "qdot_ev": [1]}' 2
run nullspace '{"J": [[1,0],[0]], "cs": [1,0], "qdot_ev": [1,2]}' 2
run nullspace '{"cs": [1,0], "qdot_ev": [1,2]}' 2
check "$OUT" "'J' in d['error']"
echo "tool_control_test: ok"
