#!/usr/bin/env bash
# Interop of tcss's candump log writer/reader with python-can (Debian's python3-can, run by
# /usr/bin/python3) and, where installed, with can-utils' log parser. ctest runs it as
#   bash tests/scripts/python_can_interop_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=${1:?source dir}
build=${2:?build dir}
tool="$build/bin/candump_log_tool"
if [[ ! -x "$tool" ]]; then
  echo "python_can_interop_test: $tool is missing; run make build first" >&2
  exit 1
fi
if ! /usr/bin/python3 -c 'import can' 2>/dev/null; then
  echo "python_can_interop_test: /usr/bin/python3 has no python-can (apt-get install python3-can)" >&2
  exit 1
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/tcss-interop.XXXXXX")
trap 'rm -rf "$work"' EXIT
/usr/bin/python3 "$src/tests/scripts/python_can_interop.py" "$tool" "$work"

# SIGINT while recording: the log must be complete and the report line printed.
"$tool" record "$work/sigint.log" >"$work/record.out" 2>"$work/record.err" &
pid=$!
for _ in $(seq 100); do grep -q recording "$work/record.err" 2>/dev/null && break; sleep 0.05; done
sleep 0.3
kill -INT "$pid"
rc=0
wait "$pid" || rc=$?
offered=$(cat "$work/record.out")
lines=$(wc -l <"$work/sigint.log")
if [[ $rc -ne 0 || -z "$offered" || "$lines" -ne "$offered" ]] ||
   ! grep -q "^log: 0 frames lost ($offered written to" "$work/record.err"; then
  echo "FAIL: SIGINT recording: rc=$rc offered=$offered lines=$lines" >&2
  cat "$work/record.err" >&2
  exit 1
fi
echo "sigint ok: $lines frames logged, $(cat "$work/record.err" | tail -1)"
"$tool" dump "$work/sigint.log" >/dev/null
