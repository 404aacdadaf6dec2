#pragma once
// Errors of the DDS wrapper. Every fallible call returns DdsResult<T> or DdsStatus; nothing in
// safetrack::ipc::dds throws except std::bad_alloc from constructors that allocate.
#include <cstdint>
#include <string>
#include <string_view>

#include "safetrack/core/expected.hpp"

namespace safetrack::ipc::dds {

enum class DdsErrc : std::uint8_t {
  kInvalidArgument,    ///< bad option (robot id too long, config given twice, ...)
  kDomainCreate,       ///< dds_create_domain failed: bad configuration or network interface
  kParticipantCreate,  ///< dds_create_participant failed: CYCLONEDDS_URI / interface problem
  kTopicCreate,        ///< dds_create_topic failed
  kWriterCreate,       ///< dds_create_writer failed
  kReaderCreate,       ///< dds_create_reader failed
  kWrite,              ///< dds_write failed (e.g. timeout of a reliable writer)
  kTake,               ///< dds_take failed
  kStatus,             ///< reading a communication status failed
  kSampleTooLarge,     ///< a received sample exceeds the capacity of the destination sample
  kMalformedSample,    ///< a received sample breaks the contract (e.g. footprint out of range)
};

/// Short stable name of an error code, e.g. "participant_create".
std::string_view to_string(DdsErrc code) noexcept;

struct DdsError {
  DdsErrc code{DdsErrc::kInvalidArgument};
  std::int32_t dds_retcode{0};  ///< Cyclone DDS_RETCODE_* (negative); 0 if not from Cyclone
  std::string message;          ///< what failed, and what to check
};

template <typename T>
using DdsResult = Expected<T, DdsError>;
using DdsStatus = Status<DdsError>;

}  // namespace safetrack::ipc::dds
