// safetrack-can-decode as a program: candump -L logs written with the codec, and the exit code
// and summary the QEMU test relies on (0 = clean; 1 = any CRC, counter, timing or bus error;
// 2 = usage or file error).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "safetrack/ipc/can/candump_log.hpp"
#include "safetrack/ipc/can/frame_codec.hpp"

namespace safetrack::ipc::can {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr std::int64_t kStart = 1'700'000'000LL * 1'000'000'000LL;

CandumpRecord record(std::int64_t stamp, std::uint32_t id, const FrameBytes& bytes) {
  CandumpRecord r;
  r.stamp_ns = stamp;
  r.interface = "vcan0";
  r.can_id = id;
  r.length = 8;
  for (std::size_t i = 0; i < 8; ++i) r.data[i] = bytes[i];
  return r;
}

/// `n` safety frames every 20 ms with status frames between them.
std::vector<CandumpRecord> clean_log(int n) {
  std::vector<CandumpRecord> out;
  for (int k = 0; k < n; ++k) {
    SafetyFrameData d;
    d.command = k % 3 == 0 ? SafetyCommandKind::kRun : SafetyCommandKind::kSlow;
    d.speed_scale = d.command == SafetyCommandKind::kRun ? 1.0 : 0.5;
    d.min_distance_m = 2.0;
    d.data_age_ms = 30;
    const auto c = static_cast<std::uint8_t>(k % 16);
    out.push_back(record(kStart + k * 20 * kMs, 0x0A0, encode_safety(d, c, 0x5354)));
    StatusFrameData s;
    s.health = HealthState::kOk;
    s.safety_counter = c;
    out.push_back(record(kStart + k * 20 * kMs + 100'000, 0x0A1, encode_status(s, c, 0x5355)));
  }
  return out;
}

class CanDecodeToolTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::make_temp_dir("can_decode"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::filesystem::path write_log(const std::vector<CandumpRecord>& records,
                                  const std::string& extra_line = {}) {
    const auto path = dir_ / ("log" + std::to_string(++logs_) + ".log");
    std::ofstream out(path);
    out << "# written by can_decode_tool_test\n";
    for (const auto& r : records) out << format_candump_line(r) << "\n";
    if (!extra_line.empty()) out << extra_line << "\n";
    return path;
  }

  int run(const std::vector<std::string>& args) {
    test::ChildProcess child(test::built_program(SAFETRACK_CAN_DECODE_PATH), args, {}, dir_,
                             "decode" + std::to_string(++runs_));
    const auto rc = child.wait_for_exit(std::chrono::seconds(20));
    output_ = child.stdout_text();
    errors_ = child.stderr_text();
    return rc.value_or(-1);
  }

  std::filesystem::path dir_;
  std::string output_;
  std::string errors_;
  int logs_{0};
  int runs_{0};
};

// Confirms a clean log passes with the right counts.
TEST_F(CanDecodeToolTest, CleanLogPasses) {
  const auto log = write_log(clean_log(50));
  EXPECT_EQ(run({"--log", log.string()}), 0) << output_ << errors_;
  EXPECT_NE(output_.find("summary: safety_frames=50 status_frames=50 other_frames=0"),
            std::string::npos)
      << output_;
  EXPECT_NE(output_.find("max_gap_ms=20.00"), std::string::npos) << output_;
  EXPECT_NE(output_.find("result=ok"), std::string::npos);
  EXPECT_NE(output_.find("safety ctr=15 slow speed=0.500 dist=2.00m ttc=none age=30ms"),
            std::string::npos)
      << output_;
}

// Confirms one flipped bit fails the run as a CRC error.
TEST_F(CanDecodeToolTest, CorruptedFrameFails) {
  auto records = clean_log(20);
  records[10].data[4] ^= 0x01;
  const auto log = write_log(records);
  EXPECT_EQ(run({"--log", log.string(), "--quiet"}), 1) << output_;
  EXPECT_NE(output_.find("crc_errors=1"), std::string::npos) << output_;
  EXPECT_NE(output_.find("result=fail"), std::string::npos);
}

// Confirms a repeated frame and a dropped frame are counter errors.
TEST_F(CanDecodeToolTest, RepeatedAndLostFramesFail) {
  auto records = clean_log(20);
  CandumpRecord again = records[6];  // safety frame 3 once more, 10 ms later: a repetition
  again.stamp_ns += 10 * kMs;
  records.insert(records.begin() + 8, again);
  EXPECT_EQ(run({"--log", write_log(records).string(), "--quiet"}), 1) << output_;
  EXPECT_NE(output_.find("counter_errors=1"), std::string::npos) << output_;

  auto lossy = clean_log(20);
  lossy.erase(lossy.begin() + 10);  // safety frame 5: gap 40 ms (< 60), counter jumps by 2
  EXPECT_EQ(run({"--log", write_log(lossy).string(), "--quiet"}), 1) << output_;
  EXPECT_NE(output_.find("lost=1"), std::string::npos) << output_;
}

// Confirms a gap beyond --max-gap-ms (default 3 periods) is a timing error.
TEST_F(CanDecodeToolTest, LateFrameIsATimingError) {
  auto records = clean_log(20);
  for (std::size_t i = 20; i < records.size(); ++i) records[i].stamp_ns += 50 * kMs;
  const auto log = write_log(records);
  EXPECT_EQ(run({"--log", log.string(), "--quiet"}), 1) << output_;
  EXPECT_NE(output_.find("timing_errors=1"), std::string::npos) << output_;
  EXPECT_EQ(run({"--log", log.string(), "--quiet", "--max-gap-ms", "80"}), 0) << output_;
}

// Confirms other ids are only counted, hex ids are accepted, and garbage lines fail.
TEST_F(CanDecodeToolTest, OtherFramesIdsAndGarbage) {
  auto records = clean_log(5);
  CandumpRecord marker;
  marker.stamp_ns = kStart + 30 * kMs;
  marker.interface = "vcan0";
  marker.can_id = 0x7F0;
  marker.length = 2;
  records.push_back(marker);
  EXPECT_EQ(run({"--log", write_log(records).string(), "--quiet", "--safety-id", "0x0A0"}), 0)
      << output_ << errors_;
  EXPECT_NE(output_.find("other_frames=1"), std::string::npos) << output_;
  EXPECT_EQ(run({"--log", write_log(clean_log(5), "not a candump line").string(), "--quiet"}), 1);
  EXPECT_NE(output_.find("decode_errors=1"), std::string::npos) << output_;
}

// Confirms a bus error frame in the log fails the run.
TEST_F(CanDecodeToolTest, ErrorFrameFails) {
  const auto log = write_log(clean_log(5), "(1700000000.050000) vcan0 20000040#0000000000000000");
  EXPECT_EQ(run({"--log", log.string()}), 1);
  EXPECT_NE(output_.find("ERROR_FRAME bus_off"), std::string::npos) << output_;
}

// Confirms an empty log (no safety frame) and a missing file fail, with different codes.
TEST_F(CanDecodeToolTest, EmptyLogAndMissingFile) {
  EXPECT_EQ(run({"--log", write_log({}).string()}), 1) << output_;
  EXPECT_NE(output_.find("too_few_frames"), std::string::npos) << output_;
  EXPECT_EQ(run({"--log", (dir_ / "missing.log").string()}), 2);
  EXPECT_EQ(run({}), 2) << "a source is required";
}

// Confirms --interface on this kernel (no CAN) is a clean usage error naming the cause.
TEST_F(CanDecodeToolTest, InterfaceWithoutCanSupport) {
  const int rc = run({"--interface", "nosuchcan0", "--duration-s", "0.1"});
  EXPECT_EQ(rc, 2);
  EXPECT_TRUE(errors_.find("no_can_support") != std::string::npos ||
              errors_.find("no_such_interface") != std::string::npos)
      << errors_;
}

}  // namespace
}  // namespace safetrack::ipc::can
