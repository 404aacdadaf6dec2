#!/bin/sh
# /init of the CAN test VM (assembled by build-image.sh, booted by run-can-test.sh). Loads the
# CAN modules, creates vcan0 (up) and vcan1 (left down), and runs one scenario per injected
# fault: candump -L logs vcan0 while can_vm_sender drives the project's CanSafetyLink and a live
# safetrack-can-decode listens. Everything the host checks is printed between markers; the host
# treats a missing marker as a failure. Powers off at the end (panic=-1 reboots, i.e. ends QEMU,
# should this script die).
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
mount -t tmpfs tmp /tmp
echo  # the firmware leaves terminal escapes on the current line
echo "===VM BOOTED $(uname -r)==="

for m in $(cat /etc/modules.order); do
  insmod "/lib/modules/$m.ko" || echo "VMFAIL insmod $m"
done
ip link add dev vcan0 type vcan || echo "VMFAIL ip link add dev vcan0 type vcan"
ip link set up vcan0 || echo "VMFAIL ip link set up vcan0"
ip link add dev vcan1 type vcan || echo "VMFAIL ip link add dev vcan1 type vcan"
ip link show vcan0

HEALTHY_MS=1500
AFTER_MS=700
for fault in unhealthy stale; do
  candump -L vcan0 > "/tmp/$fault.log" &
  dump=$!
  safetrack-can-decode --interface vcan0 --duration-s 2.9 --quiet --period-ms 20 \
    > "/tmp/$fault.live" 2>&1 &
  live=$!
  sleep 0.3
  can_vm_sender --interface vcan0 --down-interface vcan1 --fault "$fault" \
    --healthy-ms $HEALTHY_MS --after-ms $AFTER_MS --period-ms 20 --max-age-ms 100 \
    > "/tmp/$fault.sender" 2>&1
  echo "SENDER_EXIT $fault $?"
  wait $live
  echo "LIVE_EXIT $fault $?"
  kill $dump
  wait $dump
  echo "===CANLOG $fault BEGIN==="
  cat "/tmp/$fault.log"
  echo "===CANLOG $fault END==="
  echo "===SENDER $fault BEGIN==="
  cat "/tmp/$fault.sender"
  echo "===SENDER $fault END==="
  echo "===LIVE $fault BEGIN==="
  cat "/tmp/$fault.live"
  echo "===LIVE $fault END==="
done
echo "===VM DONE==="
poweroff -f
