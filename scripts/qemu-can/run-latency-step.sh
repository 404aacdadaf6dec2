#!/usr/bin/env bash
# The step test to the STOP frame on the CAN bus (issue 12; docs/LATENCY.md "To the CAN bus"):
# boots Debian's kernel under QEMU (KVM when available) with vcan, and runs safetrack-latency
# step there with safetrackd sending its safety frames on vcan0 (image: build-image.sh, the same
# as the CAN test's). Prints the tool's table and leaves the JSON and the candump log.
#
#   run-latency-step.sh --cache-dir DIR --work-dir DIR --latency safetrack-latency
#                       --daemon safetrackd [--timeout-s 600] [--kvm] [-- step options...]
#
# TCG by default: on this (nested) machine a KVM guest hangs after "Probing EDD"; --kvm tries it.
# Under TCG every instruction is emulated, so absolute figures are those of a slow machine: the
# run shows that a STOP frame follows each step and none fails open, and how the CAN path
# compares with the DDS path in the same guest.
#
# Exit: the tool's exit code inside the VM (0 all steps seen on DDS and CAN, never fail-open;
# 1 missed/fail-open; 2 error); 3 the VM did not run through; 77 no qemu-system-x86_64.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
cache_dir="" work_dir="" latency="" daemon="" timeout_s=600 kvm=0
while (($#)); do
  case "$1" in
    --cache-dir) cache_dir="$2"; shift 2 ;;
    --work-dir) work_dir="$2"; shift 2 ;;
    --latency) latency="$2"; shift 2 ;;
    --daemon) daemon="$2"; shift 2 ;;
    --timeout-s) timeout_s="$2"; shift 2 ;;
    --kvm) kvm=1; shift ;;
    --) shift; break ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "run-latency-step: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ -n "$cache_dir" && -n "$work_dir" && -n "$latency" && -n "$daemon" ]] || {
  echo "run-latency-step: --cache-dir, --work-dir, --latency and --daemon are required" >&2
  exit 2; }
qemu=$(command -v qemu-system-x86_64 || true)
if [[ -z "$qemu" ]] || ! "$qemu" -version > /dev/null 2>&1; then
  echo "run-latency-step: SKIPPED: qemu-system-x86_64 cannot run"; exit 77
fi
mkdir -p "$work_dir" "$cache_dir"
cache_dir=$(cd "$cache_dir" && pwd)
work_dir=$(cd "$work_dir" && pwd)
# The daemon is copied as /bin/safetrackd whatever its file name (e.g. /work/before/safetrackd).
stage="$work_dir/stage"
rm -rf "$stage" && mkdir -p "$stage"
cp -L "$daemon" "$stage/safetrackd"
"$here/build-image.sh" --cache-dir "$cache_dir" --work-dir "$work_dir" \
  --init "$here/latency-guest-init.sh" --bin "$latency" --bin "$stage/safetrackd"
# The step options go into the image as /etc/latency-args (appended to the initramfs).
printf '%s\n' "$*" > "$work_dir/root/etc/latency-args"
(cd "$work_dir/root" && find . | LC_ALL=C sort | "$cache_dir/busybox/bin/busybox" cpio -o -H newc \
  2> /dev/null) | gzip -1 > "$work_dir/initramfs.cpio.gz"
accel=(-accel tcg,thread=multi)
if ((kvm)) && [[ -r /dev/kvm && -w /dev/kvm ]]; then accel=(-accel kvm -cpu host); fi
cpus=$(nproc)
console="$work_dir/console.log"
echo "run-latency-step: booting (${accel[*]}, $cpus vCPUs), timeout ${timeout_s}s"
rc=0
timeout --kill-after=10 "$timeout_s" "$qemu" "${accel[@]}" -smp "$cpus" -m 1024 \
  -nographic -no-reboot -nic none -kernel "$work_dir/vmlinuz" \
  -initrd "$work_dir/initramfs.cpio.gz" -append "console=ttyS0 panic=-1 quiet loglevel=3" \
  < /dev/null > "$console.raw" 2>&1 || rc=$?
tr -d '\r' < "$console.raw" | sed 's/\x1b\[[0-9;?]*[A-Za-z]//g; s/\x1bc//g' > "$console"
section() { sed -n "/^===$1 BEGIN===\$/,/^===$1 END===\$/p" "$console" | sed '1d;$d'; }
section JSON > "$work_dir/out.json"
section CANLOG > "$work_dir/can.log"
sed -n '/^LATENCY_EXIT/,/^===JSON BEGIN===$/p' "$console" | sed '$d'
grep '^VMFAIL' "$console" || true
if ! grep -q '^===VM DONE===' "$console"; then
  echo "run-latency-step: the VM did not run through (qemu rc $rc); console: $console"
  tail -n 30 "$console"
  exit 3
fi
echo "run-latency-step: JSON $work_dir/out.json, candump log $work_dir/can.log (first 200 lines)"
exit "$(sed -n 's/^LATENCY_EXIT //p' "$console" | head -n1)"
