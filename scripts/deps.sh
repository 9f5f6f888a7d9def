#!/usr/bin/env bash
# Installs the Debian packages tcss needs to build, test and run, if any is missing.
# Idempotent: a second run with everything present does nothing and prints one line.
# Must run as root (or with sudo available) on Debian 12.
set -euo pipefail

packages=(
  build-essential cmake make pkg-config git
  libeigen3-dev libccd-dev libgtest-dev libgmock-dev libbenchmark-dev
  libtomlplusplus-dev nlohmann-json3-dev
  clang-format clang-tidy cppcheck valgrind
  can-utils iproute2 qemu-system-x86 busybox-static rt-tests stress-ng spin
  python3 python3-can python3-numpy python3-cvxopt python3-matplotlib
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "deps: all ${#packages[@]} Debian packages present"
  exit 0
fi

echo "deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO=sudo; else
    echo "deps: not root and no sudo; install these packages by hand: ${missing[*]}" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "deps: done"
