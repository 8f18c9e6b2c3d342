// A thin C++ wrapper over the Cyclone DDS 0.10 C API: owning entity handles, QoS built from a
// LinkSpec, one participant per DDS domain per process. Only dds_connector.cc uses it.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <memory>
#include <string>

#include "fast/core/error.h"
#include "fast/hydra/connector.h"

namespace fast::hydra::dds {

// Formats a Cyclone return code ("DDS_RETCODE_TIMEOUT").
std::string RetcodeName(dds_return_t rc);

// Owns one DDS entity and deletes it (and its children) on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  ~Entity() { Reset(); }
  Entity(Entity&& o) noexcept : e_(o.e_) { o.e_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      Reset();
      e_ = o.e_;
      o.e_ = 0;
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return e_; }
  void Reset();

 private:
  dds_entity_t e_ = 0;
};

// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : q_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(q_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return q_; }

 private:
  dds_qos_t* q_;
};

// QoS from the link: reliable -> RELIABLE + KEEP_ALL with at most `depth` samples outstanding
// (never drops; a writer whose reader stalls waits up to the send timeout, then fails),
// latest-value -> BEST_EFFORT + KEEP_LAST(1); AUTOMATIC liveliness with the link's lease.
void ApplyLinkQos(const LinkSpec& spec, Qos& qos);

// The participant for a domain, created with a participant lease equal to `lease_ns`, shared by
// every link of this process in that domain and deleted with the last of them.
class Participant {
 public:
  static core::Result<std::shared_ptr<Participant>> Get(std::uint32_t domain, std::int64_t lease_ns);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  dds_entity_t get() const { return participant_.get(); }

 private:
  Participant(Entity domain, Entity participant)
      : domain_(std::move(domain)), participant_(std::move(participant)) {}
  Entity domain_;
  Entity participant_;
};

}  // namespace fast::hydra::dds
