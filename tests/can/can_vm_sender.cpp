// can_vm_sender: runs inside the QEMU guest of scripts/qemu-can/run-can-test.sh, on a real Linux
// kernel with vcan. It checks the start-up link checks against real interfaces, then plays the
// daemon's fusion thread in front of a real CanSafetyLink: commands at the fusion rate for
// --healthy-ms, then an injected fault, then --after-ms more. The host checks the candump log.
//
//   can_vm_sender --interface vcan0 [--down-interface vcan1] --fault unhealthy|stale
//                 [--healthy-ms 1500] [--after-ms 700] [--period-ms 20] [--max-age-ms 100]
//
// Fault injection: just before the fault, a marker frame (id 0x7F0, data FA <mode>) goes out on
// its own socket, so the host can find the fault instant in the log's own time base.
//   unhealthy: the "fusion thread" goes on publishing, with source_healthy = false;
//   stale:     the "fusion thread" stops publishing (a hung fusion loop).
// Output lines: "CHECK <name> ok|FAIL ...", "SENDER key=value ...". Exit 0 if every CHECK passed.
#include <time.h>

#include <atomic>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>

#include "safetrack/ipc/can/can_safety_link.hpp"
#include "safetrack/ipc/can/can_socket.hpp"

namespace {

namespace can = safetrack::ipc::can;

constexpr std::uint32_t kMarkerId = 0x7F0;

int g_failures = 0;

safetrack::MonoTimeNs mono_now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<safetrack::MonoTimeNs>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void check(bool ok, const char* name, const std::string& detail) {
  std::printf("CHECK %s %s %s\n", name, ok ? "ok" : "FAIL", detail.c_str());
  std::fflush(stdout);
  if (!ok) ++g_failures;
}

void expect_open_error(const char* name, const std::string& interface, can::CanErrc expected) {
  can::CanParams p;
  p.interface = interface;
  auto link = can::CanSafetyLink::open(p);
  if (link) {
    check(false, name, "open(" + interface + ") succeeded");
    return;
  }
  check(link.error().code == expected, name,
        "open(" + interface + ") -> " + std::string(can::to_string(link.error().code)) + ": " +
            link.error().message);
}

struct Args {
  std::string interface { "vcan0" };
  std::string down_interface;
  std::string fault{"unhealthy"};
  int healthy_ms{1500};
  int after_ms{700};
  unsigned period_ms{20};
  unsigned max_age_ms{100};
  int fusion_period_ms{50};
};

bool parse(int argc, char** argv, Args& a) {
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string_view k = argv[i];
    const char* v = argv[i + 1];
    if (k == "--interface") {
      a.interface = v;
    } else if (k == "--down-interface") {
      a.down_interface = v;
    } else if (k == "--fault") {
      a.fault = v;
    } else if (k == "--healthy-ms") {
      a.healthy_ms = std::atoi(v);
    } else if (k == "--after-ms") {
      a.after_ms = std::atoi(v);
    } else if (k == "--period-ms") {
      a.period_ms = static_cast<unsigned>(std::atoi(v));
    } else if (k == "--max-age-ms") {
      a.max_age_ms = static_cast<unsigned>(std::atoi(v));
    } else if (k == "--fusion-period-ms") {
      a.fusion_period_ms = std::atoi(v);
    } else {
      std::fprintf(stderr, "can_vm_sender: unknown option %s\n", argv[i]);
      return false;
    }
  }
  return (argc % 2) == 1 && (a.fault == "unhealthy" || a.fault == "stale");
}

/// The k-th command of the scripted scene: run, then slow as something approaches, then a stop.
can::CanCommand scripted_command(std::uint64_t k, safetrack::MonoTimeNs now) {
  can::CanCommand c;
  c.stamp_ns = now;
  c.data_stamp_ns = now - 30'000'000;  // the decision used data 30 ms old
  c.source_healthy = true;
  const double distance = 3.0 - 0.1 * static_cast<double>(k % 30);  // 3.0 m .. 0.1 m
  c.frame.min_distance_m = distance;
  c.frame.time_to_collision_s = distance / 0.8;
  if (distance > 2.0) {
    c.frame.command = can::SafetyCommandKind::kRun;
    c.frame.speed_scale = 1.0;
    c.frame.fault_bits = 0;
    c.status.reason = can::SafetyReason::kNone;
  } else if (distance > 0.5) {
    c.frame.command = can::SafetyCommandKind::kSlow;
    c.frame.speed_scale = distance / 2.0;
    c.frame.fault_bits = can::fault_bit(can::SafetyReason::kTrack);
    c.status.reason = can::SafetyReason::kTrack;
  } else {
    c.frame.command = can::SafetyCommandKind::kProtectiveStop;
    c.frame.speed_scale = 0.0;
    c.frame.fault_bits = can::fault_bit(can::SafetyReason::kTrack);
    c.status.reason = can::SafetyReason::kTrack;
  }
  c.status.health = can::HealthState::kOk;
  c.status.sensors_configured = 0x03;
  c.status.sensors_ok = 0x03;
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!parse(argc, argv, args)) {
    std::fprintf(stderr, "usage: see the comment at the top of can_vm_sender.cpp\n");
    return 2;
  }

  // Start-up link checks against the real kernel.
  expect_open_error("no_such_interface", "nosuch0", can::CanErrc::kNoSuchInterface);
  expect_open_error("not_can_interface", "lo", can::CanErrc::kNotCanInterface);
  if (!args.down_interface.empty()) {
    expect_open_error("interface_down", args.down_interface, can::CanErrc::kInterfaceDown);
  }

  can::CanParams params;
  params.enabled = true;
  params.interface = args.interface;
  params.period_ms = args.period_ms;
  params.max_command_age_ms = args.max_age_ms;
  auto opened = can::CanSafetyLink::open(params);
  if (!opened) {
    check(false, "open",
          std::string(can::to_string(opened.error().code)) + ": " + opened.error().message);
    return 1;
  }
  auto& link = *opened;
  const can::InterfaceInfo& info = link->interface_info();
  check(info.index > 0 && info.mtu >= 16, "open",
        "index=" + std::to_string(info.index) + " mtu=" + std::to_string(info.mtu) +
            " txqueuelen=" + std::to_string(info.tx_queue_len) +
            " sndbuf=" + std::to_string(info.sndbuf_bytes));
  // A small send buffer: the kernel minimum is a few KiB (a handful of frames), far below the
  // default of about 200 KiB.
  check(info.sndbuf_bytes > 0 && info.sndbuf_bytes <= 16384, "small_sndbuf",
        "SO_SNDBUF=" + std::to_string(info.sndbuf_bytes));

  can::CanSocketOptions marker_options;
  marker_options.receive_error_frames = false;
  auto marker = can::CanSocket::open(args.interface, marker_options);
  if (!marker) {
    check(false, "marker_socket", marker.error().message);
    return 1;
  }

  if (auto started = link->start(); !started) {
    check(false, "start", started.error().message);
    return 1;
  }

  // The "fusion thread": fixed rate, absolute schedule.
  const safetrack::MonoTimeNs t0 = mono_now();
  const safetrack::MonoTimeNs fault_at = t0 + std::int64_t{args.healthy_ms} * 1'000'000;
  const safetrack::MonoTimeNs end_at = fault_at + std::int64_t{args.after_ms} * 1'000'000;
  const std::int64_t fusion_period = std::int64_t{args.fusion_period_ms} * 1'000'000;
  safetrack::MonoTimeNs next = t0;
  std::uint64_t k = 0;
  // The host relates candump's CLOCK_REALTIME stamps to the publish times printed below.
  {
    timespec real{};
    clock_gettime(CLOCK_REALTIME, &real);
    const safetrack::MonoTimeNs mono = mono_now();
    std::printf("CLOCKS mono_ns=%" PRId64 " real_ns=%" PRId64 "\n", mono,
                static_cast<safetrack::MonoTimeNs>(real.tv_sec) * 1'000'000'000 + real.tv_nsec);
  }
  std::uint32_t last_key = 0xFFFFFFFFU;
  bool fault_injected = false;
  can::LinkCounters at_fault{};
  while (true) {
    const safetrack::MonoTimeNs now = mono_now();
    if (now >= end_at) break;
    if (!fault_injected && now >= fault_at) {
      fault_injected = true;
      if (args.fault == "unhealthy") {
        can::CanCommand c = scripted_command(k, now);
        c.source_healthy = false;
        c.status.health = can::HealthState::kFault;
        c.status.reason = can::SafetyReason::kSensorStale;
        link->publish(c);
      }
      can::CanFrame m;
      m.id = kMarkerId;
      m.length = 2;
      m.data[0] = 0xFA;
      m.data[1] = args.fault == "unhealthy" ? 1 : 2;
      check(marker->send(m) == 0, "marker_sent", "fault=" + args.fault);
      at_fault = link->counters();
    }
    if (!fault_injected) {
      const can::CanCommand c = scripted_command(k, now);
      const safetrack::MonoTimeNs published = mono_now();
      link->publish(c);
      if (const std::uint32_t key = can::command_key(c); key != last_key) {
        // A changed command: its frame must follow at once, not at the next cyclic deadline.
        std::printf("CHANGE mono_ns=%" PRId64 " command=%u scale_byte=%u\n", published,
                    static_cast<unsigned>(c.frame.command), (key >> 8) & 0xFFU);
        last_key = key;
      }
    } else if (args.fault == "unhealthy") {
      can::CanCommand c = scripted_command(k, now);
      c.source_healthy = false;
      c.status.health = can::HealthState::kFault;
      c.status.reason = can::SafetyReason::kSensorStale;
      link->publish(c);
    }  // stale: publish nothing more
    ++k;
    next += fusion_period;
    const timespec ts{static_cast<time_t>(next / 1'000'000'000),
                      static_cast<long>(next % 1'000'000'000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  }
  const can::SendDecision final_decision = link->last_decision();
  link->stop();
  const can::LinkCounters c = link->counters();

  std::printf("SENDER fault=%s frames_sent=%" PRIu64 " status_sent=%" PRIu64 " cycles=%" PRIu64
              " overruns=%" PRIu64 " send_errors=%" PRIu64 " tx_queue_full=%" PRIu64
              " error_frames=%" PRIu64 " bus_off_events=%" PRIu64 " silent_unhealthy=%" PRIu64
              " silent_too_old=%" PRIu64 " frames_at_fault=%" PRIu64 " immediate_frames=%" PRIu64
              " final_decision=%s\n",
              args.fault.c_str(), c.frames_sent, c.status_sent, c.cycles, c.overruns, c.send_errors,
              c.tx_queue_full, c.error_frames, c.bus_off_events, c.silent_unhealthy,
              c.silent_too_old, at_fault.frames_sent, c.immediate_frames,
              std::string(can::to_string(final_decision)).c_str());
  check(c.send_errors == 0, "no_send_errors", "send_errors=" + std::to_string(c.send_errors));
  const can::SendDecision expected = args.fault == "unhealthy" ? can::SendDecision::kSourceUnhealthy
                                                               : can::SendDecision::kCommandTooOld;
  check(final_decision == expected, "silent_after_fault",
        "final decision " + std::string(can::to_string(final_decision)));
  std::fflush(stdout);
  return g_failures == 0 ? 0 : 1;
}
