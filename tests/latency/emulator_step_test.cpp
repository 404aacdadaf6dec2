// The SICK emulator's step mode: switched on, the obstacle is in the next scans (the beam
// straight ahead ends on its near side, 0.6 m) and their records say so, with the time the last
// byte was written; switched off, it is gone again. A raw CoLa-B client on loopback.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "safetrack/drivers/sick/cola.hpp"
#include "safetrack/drivers/sick/scan_data.hpp"
#include "sick_emulator.hpp"

namespace safetrack::tools {
namespace {

namespace sick = drivers::sick;

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

struct Client {
  int fd{-1};
  sick::Framer framer{sick::Encoding::kColaB, 1 << 20};
  ~Client() {
    if (fd >= 0) ::close(fd);
  }
  bool connect_to(std::uint16_t port) {
    fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    return ::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  }
  void subscribe() {
    std::array<std::byte, 64> buf{};
    sick::TelegramWriter w(buf, sick::Encoding::kColaB);
    w.command("sEN LMDscandata").u8(1);
    const auto n = w.finish();
    ASSERT_TRUE(n.has_value());
    ASSERT_EQ(::send(fd, buf.data(), *n, 0), static_cast<ssize_t>(*n));
  }
  /// The next streamed scan within 2 s: its counter and the range straight ahead [m].
  std::optional<std::pair<std::uint16_t, float>> next_scan() {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    while (std::chrono::steady_clock::now() < until) {
      for (auto p = framer.next(); !p.empty(); p = framer.next()) {
        const auto scan = sick::parse_scan_data(p, sick::Encoding::kColaB);
        if (!scan || scan->type != sick::CommandType::kSSN) continue;
        const sick::Channel* d = scan->find("DIST1");
        if (d == nullptr) continue;
        std::vector<std::uint16_t> raw(d->count);
        d->decode(raw);
        const float mm = static_cast<float>(raw[raw.size() / 2]) * d->scale;
        return std::make_pair(scan->header.scan_counter, mm * 1e-3F);
      }
      pollfd pfd{fd, POLLIN, 0};
      if (::poll(&pfd, 1, 100) <= 0) continue;
      auto area = framer.write_area();
      const ssize_t n = ::recv(fd, area.data(), area.size(), 0);
      if (n <= 0) return std::nullopt;
      framer.commit(static_cast<std::size_t>(n));
    }
    return std::nullopt;
  }
};

TEST(SickEmulatorStep, ObstacleAppearsAndVanishesWithRecords) {
  SickEmulatorOptions o;
  o.scenario = "static_only";
  o.mount = drivers::SensorMount{0.3, 0.0, 0.2, 0.0};
  o.range_noise_m = 0.0;
  o.rate_hz = 30.0;
  auto emu = SickEmulator::create(o);
  ASSERT_TRUE(emu.has_value()) << emu.error();
  std::atomic<bool> stop{false};
  std::thread t([&] { (*emu)->run(stop); });
  Client c;
  ASSERT_TRUE(c.connect_to((*emu)->port()));
  c.subscribe();

  auto first = c.next_scan();
  ASSERT_TRUE(first.has_value());
  const auto far = [](float r) { return r == 0.0F || r > 1.0F; };  // 0: no echo
  EXPECT_TRUE(far(first->second));  // nothing close ahead in static_only
  const std::uint64_t seq = (*emu)->next_sequence();
  const std::int64_t set_ns = now_ns();
  (*emu)->set_obstacle(true);
  EXPECT_TRUE((*emu)->obstacle());
  std::optional<std::pair<std::uint16_t, float>> shown;
  for (int i = 0; i < 5 && !shown; ++i) {
    auto s = c.next_scan();
    ASSERT_TRUE(s.has_value());
    if (!far(s->second)) shown = s;
  }
  ASSERT_TRUE(shown.has_value()) << "no scan showed the obstacle";
  EXPECT_NEAR(shown->second, 0.6F, 0.01F);
  // The record is stamped just after the emulator's send() returned, which may be a moment
  // after this client already read the bytes: wait (bounded) for the stamp.
  std::vector<SickSentTelegram> recs;
  const SickSentTelegram* rec = nullptr;
  for (int i = 0; i < 200; ++i) {
    recs = (*emu)->sent_since(seq);
    rec = nullptr;
    for (const auto& r : recs) {
      if (r.obstacle) {
        rec = &r;
        break;
      }
    }
    if (rec != nullptr && rec->last_byte_ns != 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_NE(rec, nullptr);
  EXPECT_EQ(rec->scan_counter, shown->first);
  EXPECT_GT(rec->last_byte_ns, set_ns);
  EXPECT_GT(rec->last_byte_ns, rec->first_beam_ns);
  for (const auto& r : recs) {
    if (r.sequence < rec->sequence) {
      EXPECT_FALSE(r.obstacle);
    }
  }

  (*emu)->set_obstacle(false);
  bool gone = false;
  for (int i = 0; i < 5 && !gone; ++i) {
    auto s = c.next_scan();
    ASSERT_TRUE(s.has_value());
    gone = far(s->second);
  }
  EXPECT_TRUE(gone);
  stop.store(true);
  t.join();
}

}  // namespace
}  // namespace safetrack::tools
