#!/usr/bin/env bash
# Fetches Debian's amd64 kernel and the four CAN modules the vcan VM needs, into a cache.
#   fetch-kernel.sh CACHE_DIR      prints the directory holding vmlinuz and modules/*.ko
# Idempotent: a kernel already unpacked in CACHE_DIR is reused without network access. The
# package is the one linux-image-amd64 depends on (linux-image-6.1.0-NN-amd64 on Debian 12);
# only vmlinuz and can.ko, can-raw.ko, can-dev.ko, vcan.ko, sch_tbf.ko are kept (decompressed if the
# package ships them as .ko.xz or .ko.zst), the .deb is deleted.
set -euo pipefail

cache=${1:?usage: fetch-kernel.sh CACHE_DIR}
mkdir -p "$cache"
cache=$(cd "$cache" && pwd)
log() { echo "vm-kernel: $*" >&2; }

# Module paths inside the package, in insmod order (the order the guest's /init uses).
# sch_tbf lets a guest step throttle an interface to provoke ENOBUFS on send.
modules=(kernel/net/can/can.ko kernel/net/can/can-raw.ko kernel/drivers/net/can/dev/can-dev.ko
         kernel/drivers/net/can/vcan.ko kernel/net/sched/sch_tbf.ko)

# True when directory $1 holds a complete unpacked kernel with every module above.
complete() {
  [ -f "$1/ready" ] && [ -f "$1/vmlinuz" ] || return 1
  local m
  for m in "${modules[@]}"; do [ -f "$1/modules/$(basename "$m")" ] || return 1; done
}

resolve() {
  apt-cache depends linux-image-amd64 2>/dev/null |
    awk '/Depends: linux-image-[0-9]/ { print $2; exit }'
}

newest_cached() {
  local d
  d=$(ls -d "$cache"/linux-image-*/ 2>/dev/null | sort -V | tail -n 1 || true)
  if [ -n "$d" ] && complete "$d"; then echo "${d%/}"; fi
}

pkg=$(resolve || true)
if [ -z "$pkg" ]; then
  if cached=$(newest_cached) && [ -n "$cached" ]; then
    log "apt-cache knows no linux-image-amd64; using cached $(basename "$cached")"
    echo "$cached"; exit 0
  fi
  log "apt-cache knows no linux-image-amd64; running apt-get update once"
  apt-get update -qq >&2
  pkg=$(resolve)
fi
[ -n "$pkg" ] || { log "cannot resolve linux-image-amd64's kernel package"; exit 1; }

dest="$cache/$pkg"
if complete "$dest"; then echo "$dest"; exit 0; fi

log "downloading $pkg (one time, ~70 MB)"
tmp=$(mktemp -d "$cache/.dl.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
download() { (cd "$tmp" && apt-get download -qq -o APT::Sandbox::User=root "$pkg" >&2); }
if ! download; then
  log "apt-get download failed; running apt-get update and retrying"
  apt-get update -qq >&2 || true
  pkg2=$(resolve || true)
  if [ -n "$pkg2" ] && [ "$pkg2" != "$pkg" ]; then
    pkg=$pkg2; dest="$cache/$pkg"
    if complete "$dest"; then echo "$dest"; exit 0; fi
  fi
  if ! download; then
    # Offline, or the mirror dropped the version: an older cached kernel serves as well.
    if cached=$(newest_cached) && [ -n "$cached" ]; then
      log "cannot download $pkg; using cached $(basename "$cached")"
      echo "$cached"; exit 0
    fi
    log "cannot download $pkg and nothing is cached in $cache"; exit 1
  fi
fi
deb=$(ls "$tmp"/*.deb)

# Unpack only what the VM needs.
patterns=('./boot/vmlinuz-*')
for m in "${modules[@]}"; do patterns+=("./lib/modules/*/$m*"); done
mkdir -p "$tmp/x"
dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$tmp/x" --wildcards "${patterns[@]}"

rm -rf "$dest.part"
mkdir -p "$dest.part/modules"
cp "$tmp"/x/boot/vmlinuz-* "$dest.part/vmlinuz"
for m in "${modules[@]}"; do
  base=$(basename "$m")
  src=$(ls "$tmp"/x/lib/modules/*/"$m"* | head -n 1)
  case "$src" in
    *.ko) cp "$src" "$dest.part/modules/$base" ;;
    *.ko.xz) xz -dc "$src" >"$dest.part/modules/$base" ;;
    *.ko.zst) zstd -qdc "$src" >"$dest.part/modules/$base" ;;
    *.ko.gz) gzip -dc "$src" >"$dest.part/modules/$base" ;;
    *) log "unexpected module file $src"; exit 1 ;;
  esac
done
ls "$tmp"/x/lib/modules >"$dest.part/kernel-release"
touch "$dest.part/ready"
rm -rf "$dest"
mv "$dest.part" "$dest"
# Older kernels in the cache are superseded.
for old in "$cache"/linux-image-*; do
  [ "$old" = "$dest" ] || rm -rf "$old"
done
log "kernel $(cat "$dest/kernel-release") ready in $dest"
echo "$dest"
