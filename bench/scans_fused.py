#!/usr/bin/env python3
"""Fraction of the scans each emulated lidar sent that safetrackd fused (issue 12, "no scan lost").

The SICK (15 Hz) and Hokuyo (40 Hz) emulators with split writes, safetrackd with each sensor's
rate_hz equal to the device rate, for DURATION_S seconds; then the emulators are stopped (their
exit line: scans sent, and scans written whole where the emulator counts them) and the daemon
(its final lines: batches fused per sensor, and the sensor stage socket receive -> ring commit).

  bench/scans_fused.py BUILD_OR_BIN_DIR DURATION_S
  SICK_EXTRA="--latency-jitter-ms 20" bench/scans_fused.py build 20   # a real TiM's jitter

BUILD_OR_BIN_DIR: a build directory or a folder holding safetrackd and the two emulators.
Prints figures; asserts nothing (bench/ measures, tests assert)."""
import os, re, signal, subprocess, sys, tempfile, time
root, dur = sys.argv[1], float(sys.argv[2])
here = os.path.dirname(os.path.abspath(__file__))
tmp = tempfile.mkdtemp(prefix="scans-fused")
def find(name):
    for d, _, files in os.walk(root):
        if name in files and os.access(os.path.join(d, name), os.X_OK):
            return os.path.join(d, name)
    sys.exit(f"{name} not found under {root}")
def emu(name, args):
    p = subprocess.Popen([find(name)] + args, stdout=subprocess.PIPE,
                         stderr=open(os.path.join(tmp, name + ".err"), "w"), text=True)
    return p, int(p.stdout.readline())
sick, sport = emu("safetrack-sick-emulator", ["--port", "0", "--scenario", "walk_around",
                  "--mount", "0.4,0.3,0.2,45", "--split-writes"] + os.environ.get("SICK_EXTRA", "").split())
hok, hport = emu("safetrack-hokuyo-emulator", ["--port", "0", "--scenario", "walk_around",
                 "--mount=-0.4,-0.3,0.2,-135", "--split-writes"])
cfg = os.path.join(tmp, "c.yaml")
open(cfg, "w").write(f"""robot_id: meas{os.getpid()}
dds: {{domain_id: {150 + os.getpid() % 50}}}
realtime: {{lock_memory: false}}
sensors:
  - name: front_left
    type: sick
    rate_hz: 15
    mount: {{x_m: 0.4, y_m: 0.3, z_m: 0.2, yaw_deg: 45}}
    sick: {{host: 127.0.0.1, port: {sport}, max_beams: 811, reconnect_max_s: 0.5}}
  - name: rear_right
    type: hokuyo
    rate_hz: 40
    mount: {{x_m: -0.4, y_m: -0.3, z_m: 0.2, yaw_deg: -135}}
    hokuyo: {{host: 127.0.0.1, port: {hport}, backoff_max_s: 0.5}}
robot: {{mobile: false}}
inputs: {{odometry: {{enabled: false}}}}
""")
env = dict(os.environ, CYCLONEDDS_URI="file://" + os.path.join(here, "..", "config", "cyclonedds-loopback.xml"))
log = open(os.path.join(tmp, "d.log"), "w")
d = subprocess.Popen([find("safetrackd"), "--config", cfg], stdout=log, stderr=log, env=env)
time.sleep(dur)
for p in (sick, hok):
    p.send_signal(signal.SIGTERM); p.wait(10)
time.sleep(1.5)
d.send_signal(signal.SIGTERM); d.wait(15); log.close()
dl = open(os.path.join(tmp, "d.log")).read()
for name, sensor in (("safetrack-sick-emulator", "front_left"), ("safetrack-hokuyo-emulator", "rear_right")):
    e = open(os.path.join(tmp, name + ".err")).read()
    sent = int(re.search(r"(\d+) scans", e).group(1))
    w = re.search(r"(\d+) scans written", e)
    m = re.search(r"final: sensor '%s': (\d+) batches fused[^\n]*" % sensor, dl)
    fused = int(m.group(1))
    lat = re.search(r"sensor '%s': socket receive[^\n]*" % sensor, dl)
    # A scan the emulator had not written whole when it stopped never reached the daemon.
    base = int(w.group(1)) if w else sent
    print(f"{sensor}: emulator sent {sent}" + (f" (written whole {base})" if w else "") +
          f", fused {fused} = {100.0 * fused / base:.2f} % of those\n   {m.group(0)}" +
          (f"\n   {lat.group(0)}" if lat else ""))
    # (The driver faults and reconnects at the end come from stopping the emulators first.)
