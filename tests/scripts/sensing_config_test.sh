#!/usr/bin/env bash
# The firmware and tcss-sim-boards load the robot model, the work cell and the people at init:
# a bad file is rejected before the first cycle with file:line:col and a sentence, and the
# defaults are found from any working directory.
# Usage: sensing_config_test.sh SRC_DIR BUILD_DIR
set -euo pipefail
src=$1; build=$(cd "$2" && pwd); bin=$build/bin
work=$(mktemp -d); trap 'rm -rf "$work"; rm -f /dev/shm/tcss-bus-sc$$-*' EXIT
expect_error() {  # expect_error PATTERN command...
  local pattern=$1; shift
  if "$@" > "$work/out" 2>&1; then echo "accepted, but should not: $*"; exit 1; fi
  grep -q -- "$pattern" "$work/out" || { echo "no '$pattern' in:"; cat "$work/out"; exit 1; }
}
printf 'name = "cell"\n[[box]]\npose = { xyz_m = [0, 0, 0] }\nhalf_extents_m = [0.1, 0, 0.1]\n' \
  > "$work/bad_cell.toml"
printf '[[person]]\nheight_m = 1.8\nwaypoints = [ { t_s = 0, xy_m = [0, 0, 0] } ]\n' \
  > "$work/bad_people.toml"
sed 's/^link_radius_m = 0.045$/link_radius_m = -1/' "$src/config/robot/yumi.toml" > "$work/bad_robot.toml"
bad_line=$(grep -n '^link_radius_m = -1' "$work/bad_robot.toml" | head -1 | cut -d: -f1)
expect_error "bad_cell.toml:4:" "$bin/tcss-firmware" --cell "$work/bad_cell.toml" --duration-s 0.01
expect_error "bad_robot.toml:$bad_line:" "$bin/tcss-firmware" --robot "$work/bad_robot.toml" --duration-s 0.01
expect_error "cannot open the robot model" "$bin/tcss-firmware" --robot "$work/none.toml"
expect_error "bad_people.toml:3:" "$bin/tcss-sim-boards" --people "$work/bad_people.toml"
expect_error "bad_cell.toml:4:" "$bin/tcss-sim-boards" --cell "$work/bad_cell.toml"
expect_error "must follow --silent-board" "$bin/tcss-sim-boards" --silent-from 1
"$bin/tcss-sim-boards" --help | grep -q -- "--silent-board B"
# The defaults from another directory: a short run that loads both and wires the sensor bus.
(cd "$work" && "$bin/tcss-firmware" --transport sim --sensor-bus sc$$-s --controller-bus sc$$-c \
  --axes-bus sc$$-a --duration-s 0.05 --out "$work/fw" --quiet --priority 0 --no-mlock)
/usr/bin/python3 -c "
import json, sys
s = json.load(open('$work/fw/summary.json'))['sensing']
assert s['enabled'] and s['boards_configured'] == 4, s
print('sensing config: bad files rejected with file:line; defaults found; 4 boards configured')
"
