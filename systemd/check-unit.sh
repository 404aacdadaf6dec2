#!/usr/bin/env bash
# Checks systemd/safetrackd.service (or, with --unit, systemd/safetrack-driver@.service) offline,
# on any machine:
#   1. `systemd-analyze verify`: syntax, directives, and that ExecStart is executable. On a
#      development machine /usr/bin/safetrackd (safetrack-driver) is not installed, so the check
#      runs on a copy of
#      the unit whose ExecStart names the build tree's binary (--binary PATH) or, without one,
#      /bin/true. Everything else in the copy is the unit as shipped. A template unit (NAME@.service)
#      is checked as its instance NAME@check.service.
#   2. `systemd-analyze security --offline=true` (systemd >= 250): prints the exposure table and
#      score (0 = most locked down, 10 = unprotected).
#
#   systemd/check-unit.sh [--binary PATH] [--max-exposure SCORE] [--unit FILE] [--quiet]
#
# Exits non-zero when the unit lacks RestartPreventExitStatus=2 or grants CAP_NET_RAW, when
# verify reports anything, or when the exposure is above --max-exposure
# (default 3.0; the shipped unit measured 2.1 "OK" with systemd 252, so this catches a
# regression). --unit checks another unit file (default: safetrackd.service next to this script).
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
unit="$here/safetrackd.service"
binary=/bin/true
max_exposure=3.0
quiet=0
while (($#)); do
  case "$1" in
    --binary) binary="$2"; shift 2 ;;
    --max-exposure) max_exposure="$2"; shift 2 ;;
    --unit) unit="$2"; shift 2 ;;
    --quiet) quiet=1; shift ;;
    -h|--help) sed -n '2,15p' "$0"; exit 0 ;;
    *) echo "check-unit: unknown option '$1' (see --help)" >&2; exit 2 ;;
  esac
done

command -v systemd-analyze >/dev/null || { echo "check-unit: systemd-analyze not found" >&2; exit 2; }
if [[ ! -x "$binary" ]]; then
  echo "check-unit: note: '$binary' is not built (yet); checking with ExecStart=/bin/true"
  binary=/bin/true
fi
binary=$(cd "$(dirname "$binary")" && pwd)/$(basename "$binary")

work=$(mktemp -d /tmp/safetrack-check-unit-XXXXXX)
trap 'rm -rf "$work"' EXIT
# The copy keeps the unit's name (a template's: an instance of it): verify and security report
# per unit name.
unit_name=$(basename "$unit")
if [[ "$unit_name" == *@.service ]]; then unit_name="${unit_name%@.service}@check.service"; fi
copy="$work/$unit_name"
sed -E "s#^ExecStart=/usr/bin/(safetrackd|safetrack-driver) #ExecStart=$binary #" "$unit" > "$copy"
grep -q "^ExecStart=$binary " "$copy" || {
  echo "check-unit: ExecStart=/usr/bin/safetrackd (or safetrack-driver) ... not found in $unit" >&2
  exit 1; }

# What the unit must say for the daemon's exit codes and privileges (docs: README, the unit).
echo "== unit policy"
if ! grep -Eq '^RestartPreventExitStatus=([^#]* )?2( |$)' "$unit"; then
  echo "check-unit: FAILED: RestartPreventExitStatus=2 missing: a configuration error (exit 2)" \
       "would be restarted StartLimitBurst times instead of stopping" >&2
  exit 1
fi
if grep -Eq '^(AmbientCapabilities|CapabilityBoundingSet)=.*CAP_NET_RAW' "$unit"; then
  echo "check-unit: FAILED: CAP_NET_RAW granted, but no code path needs it (CAN_RAW does not)" >&2
  exit 1
fi
echo "ok"

echo "== systemd-analyze verify (ExecStart=$binary)"
# verify prints problems and may still exit 0 for some of them: any output is a failure.
if ! verify_out=$(systemd-analyze verify --man=no "$copy" 2>&1) ||
   [[ -n "$verify_out" ]]; then
  echo "$verify_out"
  echo "check-unit: FAILED: systemd-analyze verify reported problems" >&2
  exit 1
fi
echo "ok"

echo "== systemd-analyze security --offline=true"
security_out=$(systemd-analyze security --offline=true --no-pager "$copy" 2>&1) || true
if ((quiet == 0)); then echo "$security_out"; fi
score=$(sed -n "s/.*Overall exposure level for $unit_name: \\([0-9.]*\\).*/\\1/p" <<<"$security_out")
if [[ -z "$score" ]]; then
  echo "$security_out"
  echo "check-unit: FAILED: no exposure score (systemd-analyze security --offline needs systemd >= 250)" >&2
  exit 1
fi
echo "exposure score: $score (max allowed $max_exposure)"
if awk -v s="$score" -v m="$max_exposure" 'BEGIN { exit !(s > m) }'; then
  echo "check-unit: FAILED: exposure $score is above $max_exposure" >&2
  exit 1
fi
