#!/usr/bin/env bash
# tcss-tool sizing and reconstruct: good inputs give the documented fields, bad inputs give
# {"error": ...} and exit 2.
set -uo pipefail
tool=$2/bin/tcss-tool
fail=0
check() {  # name, expected exit, stdin, grep pattern
  out=$(printf '%s' "$3" | "$tool" "${1%%:*}"); rc=$?
  if [ $rc -ne "$2" ] || ! grep -qE "$4" <<<"$out"; then
    echo "FAIL $1: exit $rc, output $out (wanted exit $2 and /$4/)"; fail=1
  else
    echo "ok   $1"
  fi
}
check sizing:thesis 0 '{"w_obj_m":0.1,"l_obj_m":0.1,"d_o_m":0.2,"d_s_m":0.1,"l_s_m":0.1,"n_pC":1,"n_pL":1}' '"n_sc":16.*"n_sl":2'
check sizing:missing 2 '{"w_obj_m":0.1}' '^\{"error":"missing field'
check sizing:negative 2 '{"w_obj_m":-0.1,"l_obj_m":0.1,"d_o_m":0.2,"d_s_m":0.1,"l_s_m":0.1,"n_pC":1,"n_pL":1}' 'error'
check sizing:not-json 2 '{"w_obj_m":' 'not valid JSON'
check sizing:string 2 '{"w_obj_m":"a","l_obj_m":0.1,"d_o_m":0.2,"d_s_m":0.1,"l_s_m":0.1,"n_pC":1,"n_pL":1}' 'must be a number'
I='[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]'
check reconstruct:identity 0 "{\"T_world_robot\":$I,\"T_robot_link\":$I,\"T_link_spot\":$I,\"d_m\":0.25}" '"r_o":\[0(\.0)?,0(\.0)?,0\.25\]'
check reconstruct:shifted 0 "{\"T_world_robot\":[[1,0,0,1],[0,1,0,0],[0,0,1,0],[0,0,0,1]],\"T_robot_link\":[[0,-1,0,0],[1,0,0,0],[0,0,1,0.5],[0,0,0,1]],\"T_link_spot\":[[1,0,0,0],[0,0,-1,0],[0,1,0,0.1],[0,0,0,1]],\"d_m\":0.3}" '"r_o":\[1\.3,0(\.0)?,0\.6\]'
check reconstruct:not-4x4 2 "{\"T_world_robot\":[[1,0,0]],\"T_robot_link\":$I,\"T_link_spot\":$I,\"d_m\":0.25}" 'must have 4 rows'
check reconstruct:not-rigid 2 "{\"T_world_robot\":[[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]],\"T_robot_link\":$I,\"T_link_spot\":$I,\"d_m\":0.25}" 'rotation'
check reconstruct:nan 2 "{\"T_world_robot\":$I,\"T_robot_link\":$I,\"T_link_spot\":$I,\"d_m\":NaN}" 'error'
exit $fail
