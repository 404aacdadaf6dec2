#pragma once
// Topic names, per-topic QoS and the options of writers and readers. docs/DDS.md explains each
// QoS choice.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>

#include "safetrack/ipc/dds/messages.hpp"

namespace safetrack::ipc::dds {

/// QoS of one topic. Writers always use KEEP_LAST 1. Durations of 0 mean "infinite" (none).
struct TopicQos {
  bool reliable{false};         ///< RELIABLE, else BEST_EFFORT
  bool transient_local{false};  ///< TRANSIENT_LOCAL (late joiners get the current sample)
  std::chrono::nanoseconds writer_deadline{0};  ///< offered deadline period
  std::chrono::nanoseconds reader_deadline{0};  ///< requested deadline period
  std::chrono::nanoseconds lifespan{0};         ///< writer lifespan
};

using Millis = std::chrono::milliseconds;

// Topic tags: name, sample class, QoS defaults. Writers are Writer<Tag>, readers Reader<Tag>.

struct TracksTopic {
  using Sample = TracksSample;
  using WriteArg = TracksSample&;
  static constexpr const char* kName = "safetrack/tracks";
  static constexpr TopicQos kQos{
      .reliable = false, .transient_local = false, .writer_deadline = Millis{200}};
};
struct SafetyCommandTopic {
  using Sample = SafetyCommandData;
  using WriteArg = const SafetyCommandData&;
  static constexpr const char* kName = "safetrack/safety_command";
  static constexpr TopicQos kQos{.reliable = true,
                                 .transient_local = true,
                                 .writer_deadline = Millis{200},
                                 .lifespan = Millis{500}};
};
struct HealthTopic {
  using Sample = HealthSample;
  using WriteArg = HealthSample&;
  static constexpr const char* kName = "safetrack/health";
  static constexpr TopicQos kQos{
      .reliable = true, .transient_local = true, .writer_deadline = Millis{3000}};
};
struct OdometryTopic {
  using Sample = OdometryData;
  using WriteArg = const OdometryData&;
  static constexpr const char* kName = "safetrack/odometry";
  static constexpr TopicQos kQos{.reliable = false,
                                 .transient_local = false,
                                 .writer_deadline = Millis{100},
                                 .reader_deadline = Millis{100}};
};
struct JointStateTopic {
  using Sample = JointStateSample;
  using WriteArg = JointStateSample&;
  static constexpr const char* kName = "safetrack/joint_states";
  static constexpr TopicQos kQos{.reliable = false,
                                 .transient_local = false,
                                 .writer_deadline = Millis{100},
                                 .reader_deadline = Millis{100}};
};
struct PlanTopic {
  using Sample = PlanSample;
  using WriteArg = PlanSample&;
  static constexpr const char* kName = "safetrack/planned_trajectory";
  static constexpr TopicQos kQos{.reliable = true,
                                 .transient_local = true,
                                 .writer_deadline = Millis{1000},
                                 .reader_deadline = Millis{1000}};
};

// GCC warns (-Wmissing-field-initializers) about designated initializers that leave members
// out, so the option structs have for_robot() shorthands: WriterOptions::for_robot("robot1").

struct WriterOptions {
  /// Options with the topic defaults for `robot_id`.
  static WriterOptions for_robot(std::string robot_id) {
    WriterOptions o;
    o.robot_id = std::move(robot_id);
    return o;
  }
  std::string robot_id;  ///< required, 1..limits::kRobotIdMaxLength bytes
  /// Offered deadline. nullopt: the topic's writer_deadline; 0: none. Set it to about twice the
  /// publishing period. Readers requesting a shorter deadline do not match (RxO).
  std::optional<std::chrono::nanoseconds> deadline;
  /// Lifespan of written samples. nullopt: the topic's lifespan; 0: infinite.
  std::optional<std::chrono::nanoseconds> lifespan;
};

struct ReaderOptions {
  /// Options with the topic defaults for `robot_id` (empty: every robot).
  static ReaderOptions for_robot(std::string robot_id) {
    ReaderOptions o;
    o.robot_id = std::move(robot_id);
    return o;
  }
  std::string robot_id;  ///< accept only this robot's samples; empty = every robot
  /// Requested deadline. nullopt: the topic's reader_deadline; 0: none. Only writers that
  /// offer a deadline at most this long match (RxO).
  std::optional<std::chrono::nanoseconds> deadline;
  std::int32_t history_depth{1};  ///< samples kept per robot until taken (KEEP_LAST depth)
  /// Robot readers only: a writer of the robot counts as active for this long after its newest
  /// sample was taken (Reader::active_writers). Must be positive.
  std::chrono::nanoseconds writer_window{std::chrono::seconds(2)};
  /// Request BEST_EFFORT + VOLATILE + no deadline, so that a writer of any QoS matches (for
  /// monitoring tools). Such a reader gets no history on joining.
  bool match_any_writer{false};
};

/// Communication status of a writer. Counts are totals since creation.
struct WriterStatus {
  std::uint32_t matched_readers{0};   ///< currently matched readers
  std::uint32_t missed_deadlines{0};  ///< offered deadline missed (per robot instance)
  std::uint32_t incompatible_qos{0};  ///< readers that could not match because of QoS
};

/// Communication status of a reader. Counts are totals since creation.
struct ReaderStatus {
  std::uint32_t matched_writers{0};   ///< currently matched writers
  std::uint32_t missed_deadlines{0};  ///< requested deadline missed (per robot instance)
  std::uint32_t incompatible_qos{0};  ///< writers that could not match because of QoS
  std::uint32_t lost_samples{0};      ///< samples lost in transport (best effort gaps)
  std::uint32_t rejected_samples{0};  ///< samples rejected for resource limits
};

}  // namespace safetrack::ipc::dds
