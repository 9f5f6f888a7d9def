#!/usr/bin/env bash
# tcss-scenario on the command line: --help, a shipped scenario with its three outputs, a bad
# scenario file refused with file:line:col and exit status 2.
set -euo pipefail
SRC=$1
BUILD=$2
BIN=$BUILD/bin/tcss-scenario
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

"$BIN" --help | grep -q "usage: tcss-scenario"
"$BIN" --out "$OUT" --quiet "$SRC/scenarios/empty.toml"
for f in frames.log trace.csv summary.json; do
  test -s "$OUT/empty/$f" || { echo "missing $f"; exit 1; }
done
grep -q '"completed": true' "$OUT/empty/summary.json"

printf '[scenario]\nname = "bad"\nduration_s = 10\nrobot = "r"\ncell = "c"\ntasks = ["a.mod"]\nlaw = "fast"\n' >"$OUT/bad.toml"
set +e
"$BIN" --out "$OUT" "$OUT/bad.toml" 2>"$OUT/err"
rc=$?
set -e
test "$rc" -eq 2 || { echo "exit status $rc, wanted 2"; exit 1; }
grep -q "bad.toml:7:7: \[scenario\] law must be" "$OUT/err" || { cat "$OUT/err"; exit 1; }
set +e
"$BIN" --bogus 2>/dev/null
rc=$?
set -e
test "$rc" -eq 2
echo "scenario_cli_test: ok"
