#!/usr/bin/env bash
# Real-kernel test of the CAN safety link (ctest -L qemu; docs/CAN.md "QEMU test"). This
# machine's kernel has no CAN, so the test boots Debian's kernel under QEMU with vcan, runs the
# project's CanSafetyLink there (can_vm_sender), logs the bus with candump -L, and checks the log
# here with safetrack-can-decode plus assertions:
#   - start-up link checks on real interfaces (no such interface, not CAN, down) give their errors;
#   - every safety frame: DLC 8, CRC, field ranges, alive counter +1 each frame (checked by
#     safetrack-can-decode, exit 0 required);
#   - period: mean gap at most 20 ms + 10 % (changed commands add frames between the cyclic
#     ones, so the mean may be shorter), no gap above 60 ms (3 periods, the receiver timeout
#     docs/CAN.md recommends). This is a functional check of the protocol under software
#     emulation on a shared machine, not a jitter measurement: per-frame jitter in a TCG guest
#     says nothing about the target. What must hold anywhere is that the sender keeps to its
#     schedule (mean) and a receiver with the recommended timeout never trips on healthy traffic
#     (max gap);
#   - a changed command goes out at once: the sender counted immediate frames, and for every
#     change the sender printed (publish time, CLOCK_MONOTONIC, related to candump's realtime
#     stamps by a CLOCKS line) the first frame carrying it follows within one period (the
#     median delay is printed: immediate frames make it a fraction of a millisecond, cyclic
#     ones would make it about half a period);
#   - frames stop after the injected fault: at most one safety frame within one period + 30 ms
#     of the "source unhealthy" marker; for a hung producer (stale), none later than
#     max_command_age (100 ms) + one period + 30 ms after the marker;
#   - every frame the sender counted as sent is in the log; run, slow and stop all occur.
#
#   run-can-test.sh --cache-dir DIR --work-dir DIR --sender can_vm_sender
#                   --decoder safetrack-can-decode [--timeout-s 120]
#
# Exit: 0 passed; 1 failed; 77 skipped, only when qemu-system-x86_64 cannot run at all.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
cache_dir=""
work_dir=""
sender=""
decoder=""
timeout_s=120
while (($#)); do
  case "$1" in
    --cache-dir) cache_dir="$2"; shift 2 ;;
    --work-dir) work_dir="$2"; shift 2 ;;
    --sender) sender="$2"; shift 2 ;;
    --decoder) decoder="$2"; shift 2 ;;
    --timeout-s) timeout_s="$2"; shift 2 ;;
    -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
    *) echo "run-can-test: unknown option '$1'" >&2; exit 2 ;;
  esac
done
[[ -n "$cache_dir" && -n "$work_dir" && -n "$sender" && -n "$decoder" ]] || {
  echo "run-can-test: --cache-dir, --work-dir, --sender and --decoder are required" >&2; exit 2; }

t_start=$(date +%s.%N)
elapsed() { awk -v a="$t_start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

# --- can QEMU run at all? (the only reason to skip) ---------------------------------------------
qemu=$(command -v qemu-system-x86_64 || true)
if [[ -z "$qemu" ]] || ! "$qemu" -version >/dev/null 2>&1; then
  echo "run-can-test: SKIPPED: qemu-system-x86_64 is not installed or cannot run" \
       "(apt-get install qemu-system-x86); the real-kernel CAN test did NOT run"
  exit 77
fi

failures=0
fail() { echo "run-can-test: FAIL: $*"; failures=$((failures + 1)); }
pass() { echo "run-can-test: ok: $*"; }

mkdir -p "$work_dir"
"$here/build-image.sh" --cache-dir "$cache_dir" --work-dir "$work_dir" \
  --init "$here/guest-init.sh" --bin "$sender" --bin "$decoder"
t_image=$(elapsed)

# Software emulation (TCG) by default: the scenarios take about 15 s under it, and a KVM guest
# hung at "Booting from ROM" on this nested host (2026-12-24), which would fail the test for a
# reason that is not the project's. SAFETRACK_QEMU_ACCEL=kvm uses KVM where /dev/kvm is usable.
accel=(-accel tcg)
if [[ "${SAFETRACK_QEMU_ACCEL:-}" == kvm && -r /dev/kvm && -w /dev/kvm ]]; then
  accel=(-accel kvm -accel tcg)
fi
console="$work_dir/console.log"
echo "run-can-test: booting $("$qemu" -version | head -n1) (${accel[*]}), timeout ${timeout_s}s"
qemu_rc=0
timeout --kill-after=10 "$timeout_s" "$qemu" "${accel[@]}" -m 512 -nographic -no-reboot -nic none \
  -kernel "$work_dir/vmlinuz" -initrd "$work_dir/initramfs.cpio.gz" \
  -append "console=ttyS0 panic=-1 quiet loglevel=3" </dev/null >"$console.raw" 2>&1 || qemu_rc=$?
# Without carriage returns and the firmware's terminal escapes.
tr -d '\r' < "$console.raw" | sed 's/\x1b\[[0-9;?]*[A-Za-z]//g; s/\x1bc//g' > "$console"
t_vm=$(elapsed)
if ((qemu_rc == 124 || qemu_rc == 137)); then
  fail "QEMU did not finish within ${timeout_s}s (console: $console)"
elif ((qemu_rc != 0)); then
  fail "QEMU exited with $qemu_rc (console: $console)"
fi
grep -q '===VM BOOTED' "$console" || { fail "the VM did not reach /init"; tail -n 30 "$console"; }
grep -q '^===VM DONE===' "$console" || fail "the VM did not finish its scenarios"
if grep -q '^VMFAIL' "$console"; then fail "set-up inside the VM: $(grep '^VMFAIL' "$console" | tr '\n' ';')"; fi

# Prints the console lines between ===$1 $2 BEGIN=== and ===$1 $2 END===.
section() {
  sed -n "/^===$1 $2 BEGIN===\$/,/^===$1 $2 END===\$/p" "$console" | sed '1d;$d'
}

period_ms=20
max_gap_ms=60
tolerance_ms=30
max_age_ms=100

for fault in unhealthy stale; do
  echo "run-can-test: --- scenario: $fault ---"
  log="$work_dir/$fault.log"
  section CANLOG "$fault" > "$log"
  section SENDER "$fault" > "$work_dir/$fault.sender"
  section LIVE "$fault" > "$work_dir/$fault.live"
  cat "$work_dir/$fault.sender"
  if ! grep -q "^SENDER_EXIT $fault 0\$" "$console"; then
    fail "$fault: can_vm_sender failed ($(grep "^SENDER_EXIT $fault" "$console" || echo 'no exit line'))"
  fi
  if grep -q '^CHECK .* FAIL' "$work_dir/$fault.sender"; then fail "$fault: a CHECK in the VM failed"; fi
  for c in no_such_interface not_can_interface interface_down open small_sndbuf marker_sent \
           silent_after_fault; do
    grep -q "^CHECK $c ok" "$work_dir/$fault.sender" || fail "$fault: CHECK $c missing or failed"
  done
  lines=$(grep -c '#' "$log" || true)
  if ((lines == 0)); then fail "$fault: empty candump log"; continue; fi

  # Protocol: CRC, ranges, counters, gaps (whole log).
  decoded="$work_dir/$fault.decoded"
  if "$decoder" --log "$log" --period-ms "$period_ms" --max-gap-ms "$max_gap_ms" > "$decoded"; then
    pass "$fault: safetrack-can-decode: $(tail -n1 "$decoded")"
  else
    fail "$fault: safetrack-can-decode found errors: $(tail -n1 "$decoded")"
    grep -E 'CORRUPTED|COUNTER_ERROR|TIMING_ERROR|ERROR' "$decoded" | head -n 10 || true
  fi
  summary=$(tail -n1 "$decoded")
  field() { echo "$summary" | tr ' ' '\n' | sed -n "s/^$1=//p"; }

  # Layout: every safety frame is a standard id 0A0 frame with 8 data bytes.
  bad_layout=$(awk '$3 ~ /^0A0#/ { split($3, p, "#"); if (length(p[2]) != 16) n++ } END { print n + 0 }' "$log")
  ((bad_layout == 0)) && pass "$fault: all safety frames 0A0 with DLC 8" ||
    fail "$fault: $bad_layout safety frames without 8 data bytes"

  # Timing relative to the injected fault (marker 7F0#FA.., same clock as the frames).
  marker=$(awk '$3 ~ /^7F0#FA/ { gsub(/[()]/, "", $1); print $1; exit }' "$log")
  if [[ -z "$marker" ]]; then fail "$fault: no fault marker in the log"; continue; fi
  read -r before after last_after mean_before max_before < <(awk -v m="$marker" '
    $3 ~ /^0A0#/ { gsub(/[()]/, "", $1); t = $1 + 0
      if (t < m) { if (nb > 0) { g = (t - pb) * 1000; s += g; if (g > mx) mx = g; ng++ } pb = t; nb++ }
      else { na++; la = (t - m) * 1000 } }
    END { printf "%d %d %.1f %.2f %.2f\n", nb, na, la, (ng ? s / ng : 0), mx }' "$log")
  after_text="none after it"
  ((after > 0)) && after_text="$after after it, the last ${last_after} ms after the marker"
  echo "run-can-test: $fault: $before safety frames before the fault (mean gap ${mean_before} ms," \
       "max ${max_before} ms), $after_text"
  expected_min=$(( 1500 / period_ms * 8 / 10 ))
  ((before >= expected_min)) && pass "$fault: $before frames before the fault (>= $expected_min)" ||
    fail "$fault: only $before safety frames before the fault (expected >= $expected_min)"
  awk -v m="$mean_before" -v p="$period_ms" 'BEGIN { exit !(m > 0 && m <= 1.1 * p) }' &&
    pass "$fault: mean gap ${mean_before} ms at most $period_ms ms + 10 %" ||
    fail "$fault: mean gap ${mean_before} ms above $period_ms ms + 10 %"

  # Changed commands: sent at once (counted by the sender), and each change's first frame
  # follows its publish within one period (candump's realtime stamps, the CLOCKS offset).
  immediate=$(sed -n 's/.*immediate_frames=\([0-9]*\).*/\1/p' "$work_dir/$fault.sender" | head -n1)
  [[ -n "$immediate" && "$immediate" -gt 0 ]] &&
    pass "$fault: $immediate changed commands sent at once (immediate frames)" ||
    fail "$fault: no immediate frame for a changed command (immediate_frames=${immediate:-?})"
  read -r changes followed late median_ms max_ms < <(awk -v p="$period_ms" '
    function hex(h,   i, v) { v = 0; h = toupper(h)
      for (i = 1; i <= length(h); i++) v = v * 16 + index("0123456789ABCDEF", substr(h, i, 1)) - 1
      return v }
    FNR == NR {
      if ($1 == "CLOCKS") { split($2, a, "="); split($3, b, "="); offset = b[2] - a[2] }
      if ($1 == "CHANGE") { split($2, a, "="); split($3, c, "="); split($4, d, "=")
        n++; t[n] = (a[2] + offset) / 1e9; cmd[n] = c[2] + 0; scale[n] = d[2] + 0 }
      next }
    $3 ~ /^0A0#/ { gsub(/[()]/, "", $1); split($3, q, "#")
      nf++; ft[nf] = $1 + 0; fcmd[nf] = int(hex(substr(q[2], 3, 2)) / 16) % 4
      fscale[nf] = hex(substr(q[2], 5, 2)) }
    END {
      j = 1; m = 0; mx = 0
      for (i = 1; i <= n; i++) {
        while (j <= nf && ft[j] < t[i]) j++
        for (k = j; k <= nf; k++) if (fcmd[k] == cmd[i] && fscale[k] == scale[i]) break
        if (k > nf) continue
        dl = (ft[k] - t[i]) * 1000; m++; delay[m] = dl; if (dl > mx) mx = dl; if (dl > p) lt++
      }
      for (x = 2; x <= m; x++) { v = delay[x]; y = x - 1
        while (y >= 1 && delay[y] > v) { delay[y + 1] = delay[y]; y-- } delay[y + 1] = v }
      printf "%d %d %d %.3f %.3f\n", n, m, lt + 0, (m ? delay[int((m + 1) / 2)] : -1), mx
    }' "$work_dir/$fault.sender" "$log")
  echo "run-can-test: $fault: $changes changed commands, $followed with their frame in the log," \
       "delay median ${median_ms} ms, max ${max_ms} ms"
  if ((changes > 0 && followed == changes && late == 0)); then
    pass "$fault: every changed command's frame followed within one period ($period_ms ms)"
  else
    fail "$fault: of $changes changed commands $followed had a frame, $late later than $period_ms ms"
  fi
  if [[ "$fault" == unhealthy ]]; then
    limit=$((period_ms + tolerance_ms))
    if ((after <= 1)) && awk -v l="$last_after" -v x="$limit" 'BEGIN { exit !(l <= x) }'; then
      pass "$fault: frames stopped at the fault ($after after it, within $limit ms)"
    else
      fail "$fault: $after safety frames after the fault, last ${last_after} ms after it (allowed: 1 within $limit ms)"
    fi
    faulted_status=$(awk -v m="$marker" '$3 ~ /^0A1#/ { gsub(/[()]/, "", $1); if ($1 + 0 > m) n++ } END { print n + 0 }' "$log")
    grep -q 'status .* health=fault' "$decoded" && ((faulted_status > 0)) &&
      pass "$fault: status frames go on after the fault and say health=fault ($faulted_status)" ||
      fail "$fault: no status frame with health=fault after the fault"
  else
    limit=$((max_age_ms + period_ms + tolerance_ms))
    if ((after >= 1)) && awk -v l="$last_after" -v x="$limit" 'BEGIN { exit !(l <= x) }'; then
      pass "$fault: frames went on until the command aged out, then stopped ($after after the fault, last ${last_after} ms <= $limit ms)"
    else
      fail "$fault: $after safety frames after the fault, last ${last_after} ms after it (expected >= 1, last <= $limit ms)"
    fi
  fi

  # Nothing lost between the socket and the bus; every command kind seen.
  sent=$(sed -n 's/.*frames_sent=\([0-9]*\).*/\1/p' "$work_dir/$fault.sender" | head -n1)
  [[ -n "$sent" && "$sent" == "$(field safety_frames)" ]] &&
    pass "$fault: frames_sent=$sent equals the safety frames in the log" ||
    fail "$fault: frames_sent=${sent:-?} but the log has $(field safety_frames) safety frames"
  for kind in run slow protective_stop; do
    [[ "$(field "$kind")" -gt 0 ]] 2>/dev/null || fail "$fault: no $kind command in the log"
  done

  # The live decoder inside the VM (raw socket, kernel timestamps) saw the same frames.
  live_summary=$(grep '^summary:' "$work_dir/$fault.live" || true)
  if grep -q "^LIVE_EXIT $fault 0\$" "$console" &&
     [[ "$live_summary" == *"safety_frames=$(field safety_frames) "* ]]; then
    pass "$fault: live safetrack-can-decode in the VM agrees: ${live_summary#summary: }"
  else
    fail "$fault: live decoder in the VM: $(grep "^LIVE_EXIT $fault" "$console" || true) ${live_summary:-no summary} $(head -c 300 "$work_dir/$fault.live")"
  fi
done

echo "run-can-test: timing: image ${t_image} s, whole run $(elapsed) s (VM boot and scenarios $(awk -v a="$t_image" -v b="$t_vm" 'BEGIN { printf "%.1f", b - a }') s)"
if ((failures > 0)); then
  echo "run-can-test: FAILED ($failures), console in $console"
  exit 1
fi
echo "run-can-test: PASSED"
