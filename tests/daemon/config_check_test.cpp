// safetrackd's exit codes at start-up, as a process: a bad robot model is a configuration error
// (exit 2) for --check-config and for a normal start, with the element named; an unsafe setting
// is exit 2 with its key and line; a start-up without address space is exit 1 with a named
// log line, never an abort (issue 11, items 9, 14, 16).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include "child_process.hpp"

namespace safetrack {
namespace {

using namespace std::chrono_literals;
using test::ChildProcess;

class SafetrackdExit : public ::testing::Test {
 protected:
  SafetrackdExit() : dir_(test::make_temp_dir("safetrack-exit")) {}
  ~SafetrackdExit() override { std::filesystem::remove_all(dir_); }

  /// A sim config for robot `robot` with `sensors` sim lidars and `extra` appended.
  std::filesystem::path write_config(const std::string& robot, const std::string& extra,
                                     int sensors = 1) {
    const auto path = dir_ / (robot + ".yaml");
    std::ofstream out(path);
    out << "robot_id: " << robot << "\nrealtime: {lock_memory: false}\nsensors:\n";
    for (int i = 0; i < sensors; ++i) out << "  - {name: s" << i << ", type: sim_lidar}\n";
    out << "simulation: {duration_s: 0.3}\n" << extra;
    return path;
  }

  std::filesystem::path write_file(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  std::filesystem::path dir_;
};

const std::string kBadRadiusUrdf =
    R"(<robot name="r"><link name="base"/><link name="arm_link">
<collision><geometry><cylinder radius="0,06" length="0.3"/></geometry></collision></link>
<joint name="j" type="fixed"><parent link="base"/><child link="arm_link"/></joint></robot>)";

// A URDF whose collision radius urdfdom cannot parse: --check-config and a normal start both
// exit 2 and name the value and the link (before: exit 0, the link silently without shapes).
TEST_F(SafetrackdExit, BadUrdfIsAConfigurationError) {
  const auto urdf = write_file("bad.urdf", kBadRadiusUrdf);
  const auto config = write_config("badurdf", "urdf: " + urdf.string() + "\n");
  for (const bool check : {true, false}) {
    SCOPED_TRACE(check ? "--check-config" : "start");
    std::vector<std::string> args{"--config", config.string()};
    if (check) args.insert(args.begin(), "--check-config");
    ChildProcess p(SAFETRACKD_PATH, args, {}, dir_, check ? "check" : "start");
    EXPECT_EQ(p.wait_for_exit(30s), std::optional<int>(2)) << p.stderr_text();
    const std::string err = p.stderr_text();
    EXPECT_NE(err.find("urdf: "), std::string::npos) << err;
    EXPECT_NE(err.find("radius [0,06] is not a valid float"), std::string::npos) << err;
    EXPECT_NE(err.find("Link [arm_link]"), std::string::npos) << err;
  }
}

// A URDF nested 50,000 deep (before: SIGSEGV in the loader, no log line) is exit 2, named.
TEST_F(SafetrackdExit, DeepUrdfIsAConfigurationErrorNotACrash) {
  std::string xml = "<robot name=\"r\"><link name=\"a\"/>\n";
  for (int i = 0; i < 50000; ++i) xml += "<x>";
  for (int i = 0; i < 50000; ++i) xml += "</x>";
  xml += "</robot>\n";
  const auto config =
      write_config("deepurdf", "urdf: " + write_file("deep.urdf", xml).string() + "\n");
  ChildProcess p(SAFETRACKD_PATH, {"--check-config", "--config", config.string()}, {}, dir_,
                 "deep");
  EXPECT_EQ(p.wait_for_exit(30s), std::optional<int>(2)) << p.stderr_text();
  EXPECT_NE(p.stderr_text().find("element <x> at line 2 is nested 65 deep"), std::string::npos)
      << p.stderr_text();
}

// An unsafe setting is exit 2 with file:line and key; unsafe_for_robot_use accepts it.
TEST_F(SafetrackdExit, UnsafeSettingIsExitTwoWithKeyAndLine) {
  const auto config = write_config("unsafe", "safety:\n  decision:\n    fail_safe_command: run\n");
  ChildProcess p(SAFETRACKD_PATH, {"--check-config", "--config", config.string()}, {}, dir_,
                 "unsafe");
  EXPECT_EQ(p.wait_for_exit(30s), std::optional<int>(2)) << p.stderr_text();
  EXPECT_NE(p.stderr_text().find(config.string() + ":8:5: safety.decision.fail_safe_command: "),
            std::string::npos)
      << p.stderr_text();
  const auto accepted = write_config(
      "unsafeok", "safety:\n  unsafe_for_robot_use: true\n  decision: {fail_safe_command: run}\n");
  ChildProcess ok(SAFETRACKD_PATH, {"--check-config", "--config", accepted.string()}, {}, dir_,
                  "unsafeok");
  EXPECT_EQ(ok.wait_for_exit(30s), std::optional<int>(0)) << ok.stderr_text();
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

// Out of address space the daemon exits 1 with a named "start-up failed" line instead of
// aborting on an uncaught std::system_error (before: SIGABRT, exit 134). The limit is lowered
// in 16 MB steps from where the daemon runs: with 8 sensors (8 thread stacks of 8 MB) the
// first limit that fails lands in the daemon's own thread creation, after DDS has started.
TEST_F(SafetrackdExit, OutOfAddressSpaceIsANamedStartFailure) {
  if (kSanitized) GTEST_SKIP() << "sanitizers reserve terabytes of address space";
  const auto config = write_config("aslimit", "", 8);
  std::optional<int> failure;
  std::string log;
  for (long mb = 1024; mb >= 64 && !failure; mb -= 16) {
    ChildProcess p("/usr/bin/prlimit",
                   {"--as=" + std::to_string(mb * 1024 * 1024), "--", SAFETRACKD_PATH, "--config",
                    config.string()},
                   {}, dir_, "as" + std::to_string(mb));
    const auto code = p.wait_for_exit(60s);
    ASSERT_TRUE(code.has_value()) << mb << " MB: still running";
    log = p.stdout_text() + p.stderr_text();
    ASSERT_TRUE(*code == 0 || *code == 1) << mb << " MB: exit " << *code << "\n" << log;
    if (*code == 1) failure = mb;
  }
  ASSERT_TRUE(failure.has_value()) << "never failed down to 64 MB";
  EXPECT_NE(log.find("start-up failed: "), std::string::npos) << log;
  EXPECT_EQ(log.find("terminate called"), std::string::npos) << log;
}

}  // namespace
}  // namespace safetrack
