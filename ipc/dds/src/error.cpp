#include "safetrack/ipc/dds/error.hpp"

namespace safetrack::ipc::dds {

std::string_view to_string(DdsErrc code) noexcept {
  switch (code) {
    case DdsErrc::kInvalidArgument:
      return "invalid_argument";
    case DdsErrc::kDomainCreate:
      return "domain_create";
    case DdsErrc::kParticipantCreate:
      return "participant_create";
    case DdsErrc::kTopicCreate:
      return "topic_create";
    case DdsErrc::kWriterCreate:
      return "writer_create";
    case DdsErrc::kReaderCreate:
      return "reader_create";
    case DdsErrc::kWrite:
      return "write";
    case DdsErrc::kTake:
      return "take";
    case DdsErrc::kStatus:
      return "status";
    case DdsErrc::kSampleTooLarge:
      return "sample_too_large";
    case DdsErrc::kMalformedSample:
      return "malformed_sample";
  }
  return "unknown";
}

}  // namespace safetrack::ipc::dds
