#!/bin/sh
# /init of the latency step test VM (run-latency-step.sh): the step test to the STOP frame on a
# real kernel's vcan0. safetrack-latency runs the SICK emulator in-process, starts safetrackd
# (safety.can on vcan0) and reads the safety frames on vcan0 itself; candump -L logs the bus as
# well. One kernel, one CLOCK_MONOTONIC for every stamp. Results between markers on the console.
export PATH=/bin
mount -t proc proc /proc
mount -t sysfs sys /sys
mount -t devtmpfs dev /dev 2>/dev/null
mount -t tmpfs tmp /tmp
mkdir -p /dev/shm && mount -t tmpfs shm /dev/shm
echo
echo "===VM BOOTED $(uname -r)==="
for m in $(cat /etc/modules.order); do
  insmod "/lib/modules/$m.ko" || echo "VMFAIL insmod $m"
done
ip link set up lo || echo "VMFAIL ip link set up lo"
ip link add dev vcan0 type vcan || echo "VMFAIL ip link add dev vcan0 type vcan"
ip link set up vcan0 || echo "VMFAIL ip link set up vcan0"
ARGS=$(cat /etc/latency-args)
candump -L vcan0 > /tmp/can.log &
dump=$!
echo "safetrack-latency step $ARGS"
# shellcheck disable=SC2086
safetrack-latency step --daemon /bin/safetrackd --can-interface vcan0 --work-dir /tmp/work \
  --json /tmp/out.json $ARGS > /tmp/latency.out 2>&1
echo "LATENCY_EXIT $?"
kill $dump
cat /tmp/latency.out
echo "===JSON BEGIN==="
cat /tmp/out.json
echo "===JSON END==="
echo "===CANLOG BEGIN==="
head -n 200 /tmp/can.log
echo "===CANLOG END==="
echo "===DAEMON BEGIN==="
grep -v "^.\{30\}  " /tmp/work/safetrackd.log | grep -v "health: \|safety: " | tail -n 40
echo "===DAEMON END==="
echo "===VM DONE==="
poweroff -f
