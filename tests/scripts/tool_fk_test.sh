#!/usr/bin/env bash
# tcss-tool fk and swivel: good inputs give the documented fields, bad inputs give
# {"error": "..."} and exit code 2. Usage: tool_fk_test.sh SRC_DIR BUILD_DIR
set -u
src=$1
build=$2
tool="$build/bin/tcss-tool"
py=/usr/bin/python3
robot="$src/config/robot/yumi.toml"
failures=0

fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# run NAME COMMAND INPUT EXPECTED_RC [PYTHON_CHECK on variable `o`]
run() {
  local name=$1 cmd=$2 input=$3 want_rc=$4 check=${5:-}
  local out rc
  out=$(printf '%s' "$input" | "$tool" "$cmd" 2>/dev/null)
  rc=$?
  if [ "$rc" != "$want_rc" ]; then
    fail "$name: exit $rc, expected $want_rc; output: $out"
    return
  fi
  if [ -n "$check" ]; then
    if ! OUT="$out" "$py" -c "
import json, math, os, sys
o = json.loads(os.environ['OUT'])
ok = bool($check)
sys.exit(0 if ok else 1)
"; then
      fail "$name: check failed: $check; output: ${out:0:400}"
      return
    fi
  fi
  echo "ok: $name"
}

is_error='set(o) == {"error"} and isinstance(o["error"], str) and len(o["error"]) > 10'

# ---- fk, good input ----
run "fk left at zero" fk "{\"robot\": \"$robot\", \"arm\": \"left\", \"q\": [0,0,0,0,0,0,0]}" 0 \
  'len(o["tcp"]["position"]) == 3 and len(o["tcp"]["rotation"]) == 3 and all(len(r) == 3 for r in o["tcp"]["rotation"]) and len(o["tcp"]["euler_xyz"]) == 3 and len(o["links"]) == 7 and len(o["J_task"]) == 7 and all(len(r) == 7 for r in o["J_task"]) and isinstance(o["swivel"], float) and o["links"][6]["r_end"] == o["tcp"]["position"] and max(abs(a - b) for a, b in zip(o["links"][0]["r_start"], [0.05355, 0.0725, 0.41492])) < 1e-12 and o["x_task"][6] == o["swivel"] and o["q_within_limits"] is True'
run "fk rotation is orthonormal" fk "{\"robot\": \"$robot\", \"arm\": \"right\", \"q\": [0.3,-1.0,0.4,0.5,-0.6,0.7,0.8]}" 0 \
  'all(abs(sum(o["tcp"]["rotation"][i][k] * o["tcp"]["rotation"][j][k] for k in range(3)) - (1.0 if i == j else 0.0)) < 1e-12 for i in range(3) for j in range(3)) and o["links"][0]["r_start"][1] < 0'
run "fk with qdot gives tip velocities" fk "{\"robot\": \"$robot\", \"arm\": \"right\", \"q\": [0.3,-1.0,0.4,0.5,-0.6,0.7,0.8], \"qdot\": [0.1,0.1,0.1,0.1,0.1,0.1,0.1]}" 0 \
  'o["links"][0]["v_start"] == [0.0, 0.0, 0.0] and math.sqrt(sum(x * x for x in o["links"][6]["v_end"])) > 0.01'
run "fk reports q outside limits" fk "{\"robot\": \"$robot\", \"arm\": \"left\", \"q\": [0,3.0,0,0,0,0,0]}" 0 \
  'o["q_within_limits"] is False'

# ---- fk, bad input ----
run "fk invalid JSON" fk '{"robot": ' 2 "$is_error"
run "fk missing q" fk "{\"robot\": \"$robot\", \"arm\": \"left\"}" 2 "$is_error and 'q' in o['error']"
run "fk q wrong size" fk "{\"robot\": \"$robot\", \"arm\": \"left\", \"q\": [0,0,0,0,0,0]}" 2 \
  "$is_error and '7' in o['error']"
run "fk q not numbers" fk "{\"robot\": \"$robot\", \"arm\": \"left\", \"q\": [0,0,0,\"x\",0,0,0]}" 2 "$is_error"
run "fk bad arm name" fk "{\"robot\": \"$robot\", \"arm\": \"middle\", \"q\": [0,0,0,0,0,0,0]}" 2 \
  "$is_error and 'middle' in o['error']"
run "fk robot not a string" fk '{"robot": 3, "arm": "left", "q": [0,0,0,0,0,0,0]}' 2 "$is_error"
run "fk robot file missing" fk '{"robot": "/nonexistent/robot.toml", "arm": "left", "q": [0,0,0,0,0,0,0]}' 2 \
  "$is_error and '/nonexistent/robot.toml' in o['error']"
run "fk robot file broken" fk "{\"robot\": \"$src/tests/data/robot/missing_axis.toml\", \"arm\": \"left\", \"q\": [0,0,0,0,0,0,0]}" 2 \
  "$is_error and 'missing_axis.toml:13:3:' in o['error'] and 'axis' in o['error']"
run "fk input not an object" fk '[1, 2, 3]' 2 "$is_error"

# ---- swivel ----
run "swivel elbow on -x is 0" swivel '{"shoulder": [0,0,0], "elbow": [-0.3,0,0], "wrist": [0,0.5,0]}' 0 \
  'abs(o["swivel"]) < 1e-12'
run "swivel elbow on +x is pi" swivel '{"shoulder": [0,0,0], "elbow": [0.3,0,0], "wrist": [0,0.5,0]}' 0 \
  'abs(o["swivel"] - math.pi) < 1e-12'
run "swivel elbow below is pi/2" swivel '{"shoulder": [1,2,3], "elbow": [1,2.2,2.7], "wrist": [1,2.5,3]}' 0 \
  'abs(o["swivel"] - math.pi / 2) < 1e-12'
run "swivel missing elbow" swivel '{"shoulder": [0,0,0], "wrist": [0,0.5,0]}' 2 "$is_error and 'elbow' in o['error']"
run "swivel wrong size" swivel '{"shoulder": [0,0], "elbow": [1,0,0], "wrist": [0,0.5,0]}' 2 "$is_error"
run "swivel wrist on shoulder" swivel '{"shoulder": [0,0,0], "elbow": [1,0,0], "wrist": [0,0,0]}' 2 "$is_error"

if [ "$failures" -ne 0 ]; then
  echo "$failures check(s) failed"
  exit 1
fi
echo "all tcss-tool fk/swivel checks passed"
