#pragma once
// JSON form of every safetrack DDS sample, as printed by safetrack-echo: one object per sample,
// field names as in ipc/dds/safetrack.idl, enums as lower-case strings, non-finite numbers
// (+inf "none" distances) as null.
#include <nlohmann/json.hpp>

#include "safetrack/ipc/dds/messages.hpp"

namespace safetrack::tools::echo {

nlohmann::json to_json(const ipc::dds::TracksSample& sample);
nlohmann::json to_json(const ipc::dds::SafetyCommandData& sample);
nlohmann::json to_json(const ipc::dds::HealthSample& sample);
nlohmann::json to_json(const ipc::dds::OdometryData& sample);
nlohmann::json to_json(const ipc::dds::JointStateSample& sample);
nlohmann::json to_json(const ipc::dds::PlanSample& sample);

}  // namespace safetrack::tools::echo
