#pragma once
// RAII ownership of one Cyclone DDS domain participant. Every writer and reader is created from
// a DdsContext; the context should outlive them (destroying it first deletes their DDS entities,
// after which their calls return errors, never crash).
#include <cstdint>
#include <string>

#include "safetrack/ipc/dds/error.hpp"

namespace safetrack::ipc::dds {

struct DdsContextOptions {
  /// Options for `domain_id` with the configuration from CYCLONEDDS_URI.
  static DdsContextOptions for_domain(std::uint32_t domain_id) {
    DdsContextOptions o;
    o.domain_id = domain_id;
    return o;
  }
  std::uint32_t domain_id{0};  ///< DDS domain id, 0..232 (UDP ports 7400 + 250 * id + ...)
  /// Cyclone configuration for this domain: XML text and/or "file://path" items, comma
  /// separated. Empty: Cyclone reads the CYCLONEDDS_URI environment variable (or its defaults).
  /// A non-empty config creates the domain explicitly, which only the first context of a
  /// domain in a process may do (kInvalidArgument otherwise).
  std::string config;
};

class DdsContext {
 public:
  /// Creates the participant (and the domain when options.config is set).
  /// @return kDomainCreate / kParticipantCreate with a message naming the domain, the
  ///         configuration in use and the usual causes (CYCLONEDDS_URI, network interface).
  /// @note Allocates; call at configuration time, not in the real-time loop.
  static DdsResult<DdsContext> create(const DdsContextOptions& options = {});

  DdsContext(DdsContext&& other) noexcept;
  DdsContext& operator=(DdsContext&& other) noexcept;
  DdsContext(const DdsContext&) = delete;
  DdsContext& operator=(const DdsContext&) = delete;
  ~DdsContext();

  std::uint32_t domain_id() const noexcept { return domain_id_; }
  /// Cyclone dds_entity_t of the participant, for code that needs the raw C API.
  std::int32_t participant() const noexcept { return participant_; }

 private:
  DdsContext(std::int32_t participant, std::int32_t domain, std::uint32_t domain_id) noexcept
      : participant_(participant), domain_(domain), domain_id_(domain_id) {}
  void reset() noexcept;

  std::int32_t participant_{0};
  std::int32_t domain_{0};  ///< explicitly created domain entity, 0 if none
  std::uint32_t domain_id_{0};
};

}  // namespace safetrack::ipc::dds
