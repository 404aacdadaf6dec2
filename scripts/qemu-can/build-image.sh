#!/usr/bin/env bash
# Assembles a tiny Linux VM with real SocketCAN for the CAN safety link test (docs/CAN.md):
# Debian's kernel and its CAN modules, busybox, candump/cansend, and the given programs with the
# shared libraries ldd lists. Everything comes from Debian packages fetched with
# `apt-get download` (no installation) and cached under --cache-dir, so a rerun is offline and
# fast, and a fresh CI machine only needs apt sources.
#
#   build-image.sh --cache-dir DIR --work-dir DIR --init FILE [--bin PROGRAM]...
#
# Writes WORK/vmlinuz and WORK/initramfs.cpio.gz; prints what it did. Exit non-zero on failure.
set -euo pipefail

cache_dir=""
work_dir=""
init_script=""
bins=()
while (($#)); do
  case "$1" in
    --cache-dir) cache_dir="$2"; shift 2 ;;
    --work-dir) work_dir="$2"; shift 2 ;;
    --init) init_script="$2"; shift 2 ;;
    --bin) bins+=("$2"); shift 2 ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "build-image: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ -n "$cache_dir" && -n "$work_dir" && -n "$init_script" ]] || {
  echo "build-image: --cache-dir, --work-dir and --init are required" >&2; exit 2; }

log() { echo "build-image: $*"; }
die() { echo "build-image: ERROR: $*" >&2; exit 1; }

mkdir -p "$cache_dir/debs" "$work_dir"
cache_dir=$(cd "$cache_dir" && pwd)
work_dir=$(cd "$work_dir" && pwd)

# --- fetching -----------------------------------------------------------------------------------

apt_updated=0
# Downloads package $1 into the deb cache unless a .deb of it is there; prints the .deb path.
fetch_deb() {
  local pkg="$1" deb
  deb=$(ls "$cache_dir/debs/${pkg}"_*.deb 2>/dev/null | head -n1 || true)
  if [[ -z "$deb" ]]; then
    log "apt-get download $pkg" >&2
    if ! (cd "$cache_dir/debs" && apt-get download -qq "$pkg" >/dev/null 2>"$work_dir/apt.err"); then
      if ((apt_updated == 0)) && [[ $(id -u) -eq 0 ]]; then
        log "apt-get download failed; running apt-get update once" >&2
        apt-get update -qq >&2 || true
        apt_updated=1
        (cd "$cache_dir/debs" && apt-get download -qq "$pkg" >/dev/null 2>"$work_dir/apt.err") ||
          die "apt-get download $pkg failed: $(cat "$work_dir/apt.err")"
      else
        die "apt-get download $pkg failed: $(cat "$work_dir/apt.err")"
      fi
    fi
    deb=$(ls "$cache_dir/debs/${pkg}"_*.deb 2>/dev/null | head -n1 || true)
    [[ -n "$deb" ]] || die "apt-get download $pkg left no .deb in $cache_dir/debs"
  fi
  echo "$deb"
}

# Kernel: the linux-image-amd64 meta package names the versioned image package. Once extracted,
# the kernel is reused as is (stamp file), so reruns do not follow newer uploads.
kernel_dir="$cache_dir/kernel"
if [[ ! -f "$kernel_dir/.complete" ]]; then
  meta=$(fetch_deb linux-image-amd64)
  image_pkg=$(dpkg-deb -f "$meta" Depends | tr ',' '\n' | sed -n 's/^ *\(linux-image-[0-9][^ ]*\).*/\1/p' | head -n1)
  [[ -n "$image_pkg" ]] || die "cannot find the kernel image package in the Depends of $meta"
  image_deb=$(fetch_deb "$image_pkg")
  log "extracting vmlinuz and CAN modules from $(basename "$image_deb")"
  rm -rf "$kernel_dir" && mkdir -p "$kernel_dir"
  # Only what the VM needs (the whole package unpacks to ~400 MB of modules).
  dpkg-deb --fsys-tarfile "$image_deb" |
    tar -x -C "$kernel_dir" --wildcards './boot/vmlinuz-*' './lib/modules/*/kernel/net/can' \
        './lib/modules/*/kernel/drivers/net/can'
  echo "$image_pkg" > "$kernel_dir/.complete"
fi

busybox_dir="$cache_dir/busybox"
if [[ ! -f "$busybox_dir/.complete" ]]; then
  deb=$(fetch_deb busybox-static)
  rm -rf "$busybox_dir" && dpkg -x "$deb" "$busybox_dir"
  touch "$busybox_dir/.complete"
fi
can_utils_dir="$cache_dir/can-utils"
if [[ ! -f "$can_utils_dir/.complete" ]]; then
  deb=$(fetch_deb can-utils)
  rm -rf "$can_utils_dir" && dpkg -x "$deb" "$can_utils_dir"
  touch "$can_utils_dir/.complete"
fi

busybox="$busybox_dir/bin/busybox"
[[ -x "$busybox" ]] || die "no bin/busybox in the busybox-static package"
vmlinuz=$(ls "$kernel_dir"/boot/vmlinuz-* | head -n1)
[[ -f "$vmlinuz" ]] || die "no vmlinuz in the kernel package"
modules_root=$(ls -d "$kernel_dir"/lib/modules/*/kernel | head -n1)
log "kernel $(basename "$vmlinuz") ($(cat "$kernel_dir/.complete"))"

# --- initramfs ----------------------------------------------------------------------------------

root="$work_dir/root"
rm -rf "$root"
mkdir -p "$root"/{bin,dev,etc,proc,sys,tmp,lib/modules}
cp "$busybox" "$root/bin/busybox"
for applet in sh ash mount umount insmod ip cat sleep poweroff echo kill ls dmesg grep sed \
              wait true false test '[' printf tr head tail wc date uname timeout; do
  ln -sf busybox "$root/bin/$applet"
done

# Copies a program and every shared library ldd lists, at the same absolute paths.
copy_with_libs() {
  local prog="$1" dest="$2"
  cp -L "$prog" "$dest"
  local lib
  while read -r lib; do
    [[ -n "$lib" && -f "$lib" ]] || continue
    mkdir -p "$root$(dirname "$lib")"
    [[ -f "$root$lib" ]] || cp -L "$lib" "$root$lib"
  done < <(ldd "$prog" 2>/dev/null | sed -n 's/.*=> \(\/[^ ]*\).*/\1/p; s/^[[:space:]]*\(\/[^ ]*\) (0x.*/\1/p')
}
for tool in candump cansend; do
  [[ -x "$can_utils_dir/usr/bin/$tool" ]] || die "no usr/bin/$tool in the can-utils package"
  copy_with_libs "$can_utils_dir/usr/bin/$tool" "$root/bin/$tool"
done
for b in "${bins[@]}"; do
  [[ -x "$b" ]] || die "program $b not found or not executable"
  copy_with_libs "$b" "$root/bin/$(basename "$b")"
done

# Modules and their dependencies (the `depends=` field of .modinfo), in load order.
find_module() {
  local name="$1" alt
  alt=$(echo "$name" | tr '_-' '-_')
  find "$modules_root" \( -name "$name.ko" -o -name "$name.ko.xz" -o -name "$alt.ko" \
                          -o -name "$alt.ko.xz" -o -name "$name.ko.zst" -o -name "$alt.ko.zst" \) \
       -print -quit
}
order=()
add_module() {
  local name="$1" file deps dep seen
  for seen in "${order[@]:-}"; do [[ "$seen" == "$name" ]] && return 0; done
  file=$(find_module "$name")
  [[ -n "$file" ]] || die "module $name not found in the kernel package"
  local plain="$work_dir/mod-$name.ko"
  case "$file" in
    *.ko.xz) "$busybox" unxz -c "$file" > "$plain" ;;
    *.ko.zst) command -v zstd >/dev/null || die "module $file is zstd-compressed and zstd is missing"
              zstd -dqc "$file" > "$plain" ;;
    *) cp "$file" "$plain" ;;
  esac
  deps=$(tr '\0' '\n' < "$plain" | sed -n 's/^depends=//p' | head -n1 | tr ',' ' ')
  for dep in $deps; do add_module "$dep"; done
  cp "$plain" "$root/lib/modules/$name.ko"
  order+=("$name")
}
for m in can can-raw vcan; do add_module "$m"; done
printf '%s\n' "${order[@]}" > "$root/etc/modules.order"
log "modules: ${order[*]}"

cp "$init_script" "$root/init"
chmod +x "$root/init"

(cd "$root" && find . | LC_ALL=C sort | "$busybox" cpio -o -H newc 2>/dev/null) | gzip -1 > "$work_dir/initramfs.cpio.gz"
cp "$vmlinuz" "$work_dir/vmlinuz"
log "initramfs $(du -h "$work_dir/initramfs.cpio.gz" | cut -f1) with: $(cd "$root/bin" && find . -type f ! -name busybox | sed 's|^./||' | sort | tr '\n' ' ')+ busybox"
