#include "fast/hydra/dds_wrapper.h"

#include <fmt/format.h>

#include <cstdlib>
#include <map>
#include <mutex>

namespace fast::hydra::dds {

std::string RetcodeName(dds_return_t rc) {
  return fmt::format("{} ({})", dds_strretcode(rc), rc);
}

void Entity::Reset() {
  if (e_ > 0) {
    dds_delete(e_);
  }
  e_ = 0;
}

void ApplyLinkQos(const LinkSpec& spec, Qos& qos) {
  if (spec.delivery == Delivery::kReliable) {
    dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, spec.send_timeout_ns);
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_ALL, 0);
    // At most `depth` samples in flight: a writer whose reader stops taking waits up to the send
    // timeout and then fails, as the shm and inproc rings do.
    dds_qset_resource_limits(qos.get(), static_cast<std::int32_t>(spec.depth), DDS_LENGTH_UNLIMITED,
                             DDS_LENGTH_UNLIMITED);
  } else {
    dds_qset_reliability(qos.get(), DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, 1);
  }
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_liveliness(qos.get(), DDS_LIVELINESS_AUTOMATIC, spec.lease_ns);
}

namespace {
std::mutex g_mu;
std::map<std::uint32_t, std::weak_ptr<Participant>> g_participants;
}  // namespace

core::Result<std::shared_ptr<Participant>> Participant::Get(std::uint32_t domain, std::int64_t lease_ns) {
  std::lock_guard lock(g_mu);
  if (auto p = g_participants[domain].lock()) {
    return p;
  }
  // The participant lease bounds how fast a dead process is noticed (DESIGN.md section 9).
  // A user's CYCLONEDDS_URI (interfaces, peers) still applies; the lease fragment comes last and wins.
  const char* user = std::getenv("CYCLONEDDS_URI");
  const std::string config =
      std::string(user != nullptr && *user != '\0' ? std::string(user) + "," : "") +
      fmt::format(
          "<CycloneDDS><Domain id=\"any\"><Discovery><LeaseDuration>{} ms</LeaseDuration></Discovery>"
          "</Domain></CycloneDDS>",
          std::max<std::int64_t>(lease_ns / 1'000'000, 10));
  const dds_entity_t d = dds_create_domain(domain, config.c_str());
  if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET) {
    return core::Error{fmt::format("dds_create_domain({}): {}", domain, RetcodeName(d))};
  }
  Entity dom(d > 0 ? d : 0);
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (p < 0) {
    return core::Error{fmt::format("dds_create_participant({}): {}", domain, RetcodeName(p))};
  }
  auto part = std::shared_ptr<Participant>(new Participant(std::move(dom), Entity(p)));
  g_participants[domain] = part;
  return part;
}

Participant::~Participant() {
  participant_.Reset();
  domain_.Reset();
}

}  // namespace fast::hydra::dds
