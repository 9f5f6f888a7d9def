# Helpers for the guest test steps (busybox sh). Sourced by /init, guest-tests.sh and every
# step in /tcss/guest.d/.
#
#   tcss_result NAME PASS|FAIL|SKIP [DETAIL...]   one result line the host collects
#   tcss_data TAG FILE                           each line of FILE as "TCSS-DATA TAG <line>",
#                                                for checks made on the host (tests/vm/host.d/)
#   tcss_info TEXT...                            a free-form line kept in the summary log

tcss_result() {
  _name=$1
  _status=$2
  shift 2
  echo "TCSS-RESULT $_name $_status $*"
}

tcss_data() {
  while IFS= read -r _line; do echo "TCSS-DATA $1 $_line"; done <"$2"
}

tcss_info() {
  echo "TCSS-INFO $*"
}
