#include "safetrack/ipc/dds/context.hpp"

#include <dds/dds.h>

#include <cstdlib>
#include <string>
#include <type_traits>
#include <utility>

namespace safetrack::ipc::dds {

static_assert(std::is_same_v<dds_entity_t, std::int32_t>);

namespace {

std::string describe_config(const DdsContextOptions& options) {
  if (!options.config.empty()) {
    return "the configuration passed in DdsContextOptions::config";
  }
  const char* uri = std::getenv("CYCLONEDDS_URI");
  if (uri == nullptr || *uri == '\0') {
    return "Cyclone defaults (CYCLONEDDS_URI is not set)";
  }
  return std::string("CYCLONEDDS_URI='") + uri + "'";
}

DdsError creation_error(DdsErrc code, const char* what, dds_return_t rc,
                        const DdsContextOptions& options) {
  std::string msg = std::string(what) + " for DDS domain " + std::to_string(options.domain_id) +
                    " failed: " + dds_strretcode(rc) +
                    ". Configuration in use: " + describe_config(options) +
                    ". Check that the configuration parses, that the network interface it names "
                    "exists and is up (ip link), and that the domain id is at most 232; for a "
                    "loopback-only setup use "
                    "CYCLONEDDS_URI=file:///etc/safetrack/cyclonedds-loopback.xml";
  return DdsError{code, rc, std::move(msg)};
}

}  // namespace

DdsResult<DdsContext> DdsContext::create(const DdsContextOptions& options) {
  dds_entity_t domain = 0;
  if (!options.config.empty()) {
    domain = dds_create_domain(options.domain_id, options.config.c_str());
    if (domain == DDS_RETCODE_PRECONDITION_NOT_MET) {
      return Unexpected{DdsError{
          DdsErrc::kInvalidArgument, domain,
          "DDS domain " + std::to_string(options.domain_id) +
              " already exists in this process: only its first DdsContext may pass a config"}};
    }
    if (domain < 0) {
      return Unexpected{
          creation_error(DdsErrc::kDomainCreate, "dds_create_domain", domain, options)};
    }
  }
  const dds_entity_t participant = dds_create_participant(options.domain_id, nullptr, nullptr);
  if (participant < 0) {
    if (domain > 0) {
      dds_delete(domain);
    }
    return Unexpected{creation_error(DdsErrc::kParticipantCreate, "dds_create_participant",
                                     participant, options)};
  }
  return DdsContext(participant, domain, options.domain_id);
}

DdsContext::DdsContext(DdsContext&& other) noexcept
    : participant_(std::exchange(other.participant_, 0)),
      domain_(std::exchange(other.domain_, 0)),
      domain_id_(other.domain_id_) {}

DdsContext& DdsContext::operator=(DdsContext&& other) noexcept {
  if (this != &other) {
    reset();
    participant_ = std::exchange(other.participant_, 0);
    domain_ = std::exchange(other.domain_, 0);
    domain_id_ = other.domain_id_;
  }
  return *this;
}

DdsContext::~DdsContext() {
  reset();
}

void DdsContext::reset() noexcept {
  if (participant_ > 0) {
    dds_delete(participant_);  // deletes every topic, writer and reader created from it
    participant_ = 0;
  }
  if (domain_ > 0) {
    dds_delete(domain_);
    domain_ = 0;
  }
}

}  // namespace safetrack::ipc::dds
