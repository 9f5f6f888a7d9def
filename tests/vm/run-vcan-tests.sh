#!/usr/bin/env bash
# make test-vcan: the SocketCAN tests on a real Linux CAN stack inside a qemu VM.
#   tests/vm/run-vcan-tests.sh [BUILD_DIR]
# 1. fetch Debian's kernel and CAN modules once (fetch-kernel.sh, cached),
# 2. build the VM's programs (vm-targets.txt) in BUILD_DIR,
# 3. pack an initramfs: busybox, the CAN modules, can-utils with their shared libraries,
#    those programs with their shared libraries, /init, guest-tests.sh, guest-lib.sh and guest.d/,
# 4. boot it under qemu-system-x86_64 (TCG, no KVM needed) with a time limit,
# 5. collect the TCSS-RESULT lines from the serial log, run the host checks in host.d/, and
#    fail on any FAIL or on a name of expected-results.txt that is missing.
# Environment: TCSS_VM_CACHE (kernel cache; default /var/cache/tcss-vm, or BUILD/vm-cache when
# that is not writable), TCSS_VM_TARGETS (overrides
# vm-targets.txt), TCSS_VM_TOOLS (host programs copied with their libraries), TCSS_VM_TIMEOUT_S
# (default 600), TCSS_VM_MEM_MB (default 512), JOBS. docs/vcan-vm.md explains it all.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
cd "$root"
build=${1:-build}
mkdir -p "$build"
build=$(cd "$build" && pwd)
work="$build/vm"
timeout_s=${TCSS_VM_TIMEOUT_S:-600}
mem_mb=${TCSS_VM_MEM_MB:-512}
jobs=${JOBS:-2}
tools=${TCSS_VM_TOOLS:-"candump cansend cangen canplayer cansequence tc"}
t_start=$(date +%s.%N)

say() { echo "test-vcan: $*"; }
die() { echo "test-vcan: error: $*" >&2; exit 1; }
elapsed() { awk -v a="$t_start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

for tool in qemu-system-x86_64 busybox dpkg-deb apt-get gzip ldd cmake strip; do
  command -v "$tool" >/dev/null || die "$tool not found; run make deps"
done
busybox_bin=$(command -v busybox)
if ldd "$busybox_bin" >/dev/null 2>&1; then die "$busybox_bin is dynamic; install busybox-static"; fi

# 1. Kernel.
if [ -n "${TCSS_VM_CACHE:-}" ]; then
  cache=$TCSS_VM_CACHE
elif mkdir -p /var/cache/tcss-vm 2>/dev/null && [ -w /var/cache/tcss-vm ]; then
  cache=/var/cache/tcss-vm
else
  cache="$build/vm-cache"
fi
kdir=$("$here/fetch-kernel.sh" "$cache")
say "kernel $(cat "$kdir/kernel-release") from $kdir ($(elapsed) s)"

# 2. Programs: the targets of vm-targets.txt from the normal build, copied with the shared
# libraries ldd lists (libccd and toml++ exist only as shared libraries in Debian, so the
# programs are not linked statically).
if [ -n "${TCSS_VM_TARGETS:-}" ]; then
  read -r -a targets <<<"$TCSS_VM_TARGETS"
else
  mapfile -t targets < <(sed 's/#.*//; s/[[:space:]]//g; /^$/d' "$here/vm-targets.txt")
fi
[ -f "$build/CMakeCache.txt" ] || die "$build is not configured; run make build first"
say "building ${targets[*]} in $build"
cmake --build "$build" -j "$jobs" --target "${targets[@]}" >"$work.build.log" 2>&1 ||
  { tail -n 40 "$work.build.log"; die "build failed (log: $work.build.log)"; }

# 3. Initramfs.
rm -rf "$work"
stage="$work/root"
mkdir -p "$stage"/{bin,sbin,usr/bin,usr/sbin,lib/modules,proc,sys,dev,tmp,run,opt/tcss/bin,tcss}
cp "$busybox_bin" "$stage/bin/busybox"
for applet in $("$busybox_bin" --list); do
  # A host tool of the same name (tc) replaces the applet, so it must not shadow it on PATH.
  case " $tools " in *" $applet "*) continue ;; esac
  [ -e "$stage/bin/$applet" ] || ln -s busybox "$stage/bin/$applet"
done
for m in can can-raw can-dev vcan sch_tbf; do cp "$kdir/modules/$m.ko" "$stage/lib/modules/"; done

# Copies a program and the shared libraries ldd lists, at the same paths, into the stage.
copy_with_libs() {
  local src=$1 dest=$2 lib
  mkdir -p "$stage/$(dirname "$dest")"
  cp -L "$src" "$stage/$dest"
  while read -r lib; do
    [ -n "$lib" ] && [ ! -e "$stage$lib" ] || continue
    mkdir -p "$stage$(dirname "$lib")"
    cp -L "$lib" "$stage$lib"
  done < <(ldd "$src" 2>/dev/null | awk '/=> \// { print $3 } /^[[:space:]]*\/[^ ]+ \(/ { print $1 }')
}
for tool in $tools; do
  path=$(command -v "$tool" || true)
  [ -n "$path" ] || die "$tool not found; run make deps (can-utils)"
  copy_with_libs "$path" "/usr/bin/$tool"
done
nbin=0
for t in "${targets[@]}"; do
  exe="$build/bin/$t"
  [ -x "$exe" ] || die "$exe was not built"
  copy_with_libs "$exe" "/opt/tcss/bin/$t"
  # Without their debug information: the initramfs is unpacked into the VM's memory.
  strip --strip-debug "$stage/opt/tcss/bin/$t"
  nbin=$((nbin + 1))
done
# The files the scenarios name (robot, work cell, task programs), at the same relative paths.
mkdir -p "$stage/opt/tcss/share"
cp -r "$root/config" "$root/tasks" "$root/scenarios" "$stage/opt/tcss/share/"
cp "$here/init" "$stage/init"
cp "$here/guest-tests.sh" "$here/guest-lib.sh" "$stage/tcss/"
cp -r "$here/guest.d" "$stage/tcss/guest.d"
chmod +x "$stage/init"
if [ "$(id -u)" -eq 0 ]; then mknod -m 600 "$stage/dev/console" c 5 1; fi
(cd "$stage" && find . | sort | "$busybox_bin" cpio -o -H newc 2>/dev/null) | gzip -1 >"$work/initramfs.cpio.gz"
say "initramfs $(du -k "$work/initramfs.cpio.gz" | cut -f1) KiB: busybox, 5 modules, $tools, $nbin tcss program(s) ($(elapsed) s)"

# 4. Boot.
serial="$work/serial.log"
say "booting qemu (TCG, ${mem_mb} MiB, limit ${timeout_s} s); serial log $serial"
set +e
timeout --kill-after=10 "$timeout_s" qemu-system-x86_64 -accel tcg,thread=multi -m "$mem_mb" -smp 2 \
  -kernel "$kdir/vmlinuz" -initrd "$work/initramfs.cpio.gz" \
  -append "console=ttyS0 panic=-1 quiet" \
  -display none -monitor none -serial "file:$serial" -nic none -no-reboot </dev/null \
  >"$work/qemu.log" 2>&1
qemu_rc=$?
set -e
say "qemu exited with $qemu_rc ($(elapsed) s)"

# 5. Results.
results="$work/results.txt"
sed -n 's/\r$//; /^TCSS-RESULT /p' "$serial" >"$results" || true
for check in "$here"/host.d/*.sh; do
  [ -f "$check" ] || continue
  bash "$check" "$serial" "$build" | grep '^TCSS-RESULT ' >>"$results" || true
done

fail=0
problems=()
if [ $qemu_rc -eq 124 ] || [ $qemu_rc -eq 137 ]; then
  problems+=("the VM did not finish within ${timeout_s} s")
  fail=1
elif [ $qemu_rc -ne 0 ]; then
  problems+=("qemu exited with $qemu_rc: $(head -c 400 "$work/qemu.log")")
  fail=1
fi
if ! grep -q '^TCSS-VM-DONE' <(sed 's/\r$//' "$serial"); then
  problems+=("the guest never reached TCSS-VM-DONE")
  fail=1
fi

echo
echo "== vcan VM results ($(sed -n 's/\r$//; s/^TCSS-VM-BOOT //p' "$serial" | head -n 1))"
npass=0 nfail=0 nskip=0
while read -r _ name status detail; do
  printf '  %-4s %-32s %s\n' "$status" "$name" "$detail"
  case $status in
    PASS) npass=$((npass + 1)) ;;
    SKIP) nskip=$((nskip + 1)) ;;
    *) nfail=$((nfail + 1)); fail=1 ;;
  esac
done <"$results"
while read -r name; do
  if ! awk -v n="$name" '$2 == n { found = 1 } END { exit !found }' "$results"; then
    printf '  %-4s %-32s %s\n' MISS "$name" "expected result not reported"
    nfail=$((nfail + 1))
    fail=1
  fi
done < <(sed 's/#.*//; s/[[:space:]]//g; /^$/d' "$here/expected-results.txt")
sed -n 's/\r$//; s/^TCSS-INFO /  info /p' "$serial"
for p in "${problems[@]}"; do echo "  !!   $p"; done
if [ $fail -ne 0 ]; then
  echo "  last lines of the serial log ($serial):"
  sed 's/\r$//' "$serial" | grep -v '^TCSS-' | tail -n 25 | sed 's/^/    | /'
  [ -s "$serial" ] || echo "    (empty: the kernel printed nothing; see $work/qemu.log)"
fi
say "took $(elapsed) s"
echo "test-vcan: $npass passed, $nfail failed, $nskip skipped"
exit $fail
