#!/usr/bin/env bash
# The report of a scenario run (docs/scenarios.md): tcss-scenario writes report.html, which
# links every PNG it shows by a relative name; each of them exists and is a PNG; report.py
# refuses a directory without outputs. Without Debian's python3 and matplotlib the report
# cannot be made: then tcss-scenario must warn and still exit by the run's result.
set -euo pipefail
SRC=$1
BUILD=$2
BIN=$BUILD/bin/tcss-scenario
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT

set +e
"$BIN" --out "$OUT" --quiet "$SRC/scenarios/empty.toml" 2>"$OUT/err"
rc=$?
set -e
test "$rc" -eq 0 || { echo "exit status $rc"; cat "$OUT/err"; exit 1; }
DIR=$OUT/empty
if ! /usr/bin/python3 -c 'import matplotlib' 2>/dev/null; then
  grep -q "warning: no report.html" "$OUT/err" || { echo "no warning without matplotlib"; exit 1; }
  echo "report_test: matplotlib missing, the warning was given"
  exit 0
fi
test -s "$DIR/report.html" || { echo "no report.html"; cat "$OUT/err"; exit 1; }
test ! -s "$OUT/err" || { echo "stderr not empty:"; cat "$OUT/err"; exit 1; }
grep -q "Policies" "$DIR/report.html"
grep -q "completed in" "$DIR/report.html"
mapfile -t pngs < <(grep -o 'src="[^"]*"' "$DIR/report.html" | sed 's/^src="//; s/"$//')
test "${#pngs[@]}" -ge 10 || { echo "only ${#pngs[@]} images"; exit 1; }
for p in "${pngs[@]}"; do
  case "$p" in
    /* | *..* | *://*) echo "not a relative link: $p"; exit 1 ;;
  esac
  test -s "$DIR/$p" || { echo "missing $p"; exit 1; }
  sig=$(head -c 8 "$DIR/$p" | od -An -tx1 | tr -d ' \n')
  test "$sig" = "89504e470d0a1a0a" || { echo "$p is not a PNG ($sig)"; exit 1; }
done
# every PNG written is shown
for f in "$DIR"/*.png; do
  grep -q "src=\"$(basename "$f")\"" "$DIR/report.html" || { echo "$(basename "$f") not linked"; exit 1; }
done

# --no-report: no page
rm -f "$DIR/report.html"
"$BIN" --out "$OUT" --quiet --no-report "$SRC/scenarios/empty.toml"
test ! -e "$DIR/report.html" || { echo "--no-report wrote report.html"; exit 1; }

# no interpreter: a warning that says what to install, and the run's own exit status
set +e
TCSS_REPORT_PYTHON=/nonexistent/python3 "$BIN" --out "$OUT" --quiet --no-baselines \
  "$SRC/scenarios/empty.toml" 2>"$OUT/err3"
rc=$?
set -e
test "$rc" -eq 0 || { echo "without python: exit $rc"; exit 1; }
grep -q "warning: no report.html: /nonexistent/python3 not found" "$OUT/err3" || { cat "$OUT/err3"; exit 1; }
grep -q "python3-matplotlib" "$OUT/err3"
test ! -e "$DIR/report.html" || { echo "report.html without python"; exit 1; }

# a real-time run's outputs: some trace rows without the firmware's cells (no firmware tick
# matched them), and the summary of a run whose firmware trace could not be joined
# (relaxed_cycles and max_exec_at_s null): the report is still made, with every figure
RT=$OUT/realtime
mkdir -p "$RT"
/usr/bin/python3 - "$DIR" "$RT" <<'PY'
import csv, json, sys
src, dst = sys.argv[1:3]
s = json.load(open(src + "/summary.json"))
s["mode"], s["bus"] = "realtime", "sim"
s["relaxed_cycles"] = None
s["max_exec_at_s"] = None
json.dump(s, open(dst + "/summary.json", "w"))
firmware = ["danger_l", "danger_r", "csm_l", "csm_r", "cs_l", "cs_r", "modified_l", "modified_r",
            "faults", "returns_l", "returns_r", "reaction_l", "reaction_r", "qp_relaxation",
            "qp_fallback"]
with open(src + "/trace.csv", newline="") as f, open(dst + "/trace.csv", "w", newline="") as g:
    r = csv.reader(f)
    w = csv.writer(g, lineterminator="\n")
    header = next(r)
    w.writerow(header)
    blank = [header.index(c) for c in firmware]
    for n, row in enumerate(r):
        if n % 3 == 0 or n < 20:
            for i in blank:
                row[i] = ""
        w.writerow(row)
PY
/usr/bin/python3 "$SRC/scripts/report.py" "$RT" --quiet 2>"$OUT/err4" || { cat "$OUT/err4"; exit 1; }
test -s "$RT/report.html" || { echo "no report.html of a real-time run"; exit 1; }
test "$(ls "$RT"/*.png | wc -l)" -eq "$(ls "$DIR"/*.png | wc -l)" || { echo "real-time: figures missing"; exit 1; }
grep -q "realtime" "$RT/report.html"

# report.py on a directory without outputs: exit status 2 with a message
mkdir -p "$OUT/nothing"
set +e
/usr/bin/python3 "$SRC/scripts/report.py" "$OUT/nothing" 2>"$OUT/err2"
rc=$?
set -e
test "$rc" -eq 2 || { echo "report.py on an empty directory: exit $rc"; exit 1; }
grep -q "summary.json" "$OUT/err2"
echo "report_test: ok"
