#include "fast/hydra/dds_connector.h"

#include <fmt/format.h>

#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

#include "fast/hydra/dds_wrapper.h"
#include "hydra_frame.h"

namespace fast::hydra {
namespace {

using dds::Entity;
using dds::Participant;
using dds::Qos;
using dds::RetcodeName;

struct TopicEnds {
  std::shared_ptr<Participant> participant;
  Entity topic;
};

core::Result<TopicEnds> MakeTopic(const LinkSpec& spec) {
  if (spec.name.empty() || spec.max_message_bytes == 0) {
    return core::Error{"bad DDS link spec"};
  }
  auto part = Participant::Get(spec.dds_domain, spec.lease_ns);
  if (!part.ok()) {
    return part.error();
  }
  const std::string name = DdsTopicName(spec.name);
  const dds_entity_t t =
      dds_create_topic(part.value()->get(), &fast_hydra_Frame_desc, name.c_str(), nullptr, nullptr);
  if (t < 0) {
    return core::Error{fmt::format("dds_create_topic {}: {}", name, RetcodeName(t))};
  }
  return TopicEnds{std::move(part).value(), Entity(t)};
}

class DdsWriter final : public LinkWriter {
 public:
  DdsWriter(TopicEnds ends, Entity writer, std::uint32_t max_bytes, std::int64_t timeout_ns)
      : ends_(std::move(ends)), writer_(std::move(writer)), max_bytes_(max_bytes), timeout_ns_(timeout_ns) {}
  ~DdsWriter() override {
    writer_.Reset();
    ends_.topic.Reset();
  }
  Transport transport() const override { return Transport::kDds; }

  core::Status Send(std::span<const std::byte> m) override {
    if (m.empty() || m.size() > max_bytes_) {
      return core::Error{fmt::format("message of {} bytes outside 1..{}", m.size(), max_bytes_)};
    }
    fast_hydra_Frame f{};
    // The sample only borrows the bytes: Cyclone serialises during dds_write.
    f.data._buffer = reinterpret_cast<std::uint8_t*>(const_cast<std::byte*>(m.data()));
    f.data._length = static_cast<std::uint32_t>(m.size());
    f.data._maximum = f.data._length;
    f.data._release = false;
    const dds_return_t rc = dds_write(writer_.get(), &f);
    if (rc == DDS_RETCODE_TIMEOUT) {
      return core::Error{
          fmt::format("DDS link full for {} ms: the reader is not draining", timeout_ns_ / 1000000)};
    }
    if (rc != DDS_RETCODE_OK) {
      return core::Error{fmt::format("dds_write: {}", RetcodeName(rc))};
    }
    return {};
  }

  core::Status WaitForReader(std::int64_t timeout_ns) override {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
    for (;;) {
      dds_publication_matched_status_t st{};
      const dds_return_t rc = dds_get_publication_matched_status(writer_.get(), &st);
      if (rc != DDS_RETCODE_OK) {
        return core::Error{fmt::format("publication status: {}", RetcodeName(rc))};
      }
      if (st.current_count > 0) {
        return {};
      }
      if (std::chrono::steady_clock::now() >= deadline) {
        return core::Error{fmt::format("no DDS reader matched within {} ms", timeout_ns / 1000000)};
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

 private:
  TopicEnds ends_;
  Entity writer_;
  std::uint32_t max_bytes_;
  std::int64_t timeout_ns_;
};

class DdsReader final : public LinkReader {
 public:
  DdsReader(TopicEnds ends, Entity reader, Entity waitset, Entity cond)
      : ends_(std::move(ends)),
        reader_(std::move(reader)),
        waitset_(std::move(waitset)),
        cond_(std::move(cond)) {}
  ~DdsReader() override {
    waitset_.Reset();
    cond_.Reset();
    reader_.Reset();
    ends_.topic.Reset();
  }
  Transport transport() const override { return Transport::kDds; }

  core::Result<std::size_t> TryReceive(std::span<std::byte> buf) override {
    if (next_ == batch_.size()) {
      if (auto st = TakeBatch(); !st.ok()) {
        return st.error();
      }
      if (batch_.empty()) {
        return std::size_t{0};
      }
    }
    const std::vector<std::byte>& m = batch_[next_];
    if (m.size() > buf.size()) {
      ++next_;
      return core::Error{
          fmt::format("DDS sample of {} bytes exceeds the {} byte buffer", m.size(), buf.size())};
    }
    std::memcpy(buf.data(), m.data(), m.size());
    ++next_;
    return m.size();
  }

  core::Result<std::size_t> Receive(std::span<std::byte> buf, std::int64_t timeout_ns) override {
    auto r = TryReceive(buf);
    if (!r.ok() || *r > 0) {
      return r;
    }
    const dds_return_t w = dds_waitset_wait(waitset_.get(), nullptr, 0, timeout_ns);
    if (w < 0) {
      return core::Error{fmt::format("dds_waitset_wait: {}", RetcodeName(w))};
    }
    return TryReceive(buf);
  }

  bool WriterAlive() override {
    dds_liveliness_changed_status_t st{};
    if (dds_get_liveliness_changed_status(reader_.get(), &st) != DDS_RETCODE_OK) {
      return false;
    }
    if (st.alive_count > 0) {
      seen_alive_ = true;
    }
    return !(seen_alive_ && st.alive_count == 0);
  }

 private:
  // Takes up to kBatch samples in one call (one lock and one loan instead of one per sample).
  core::Status TakeBatch() {
    constexpr int kBatch = 32;
    void* samples[kBatch] = {};
    dds_sample_info_t info[kBatch];
    batch_.clear();
    next_ = 0;
    const dds_return_t n = dds_take(reader_.get(), samples, info, kBatch, kBatch);
    if (n < 0) {
      return core::Error{fmt::format("dds_take: {}", RetcodeName(n))};
    }
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) {
        continue;  // a dispose or no-writers notification, not data
      }
      const auto* f = static_cast<const fast_hydra_Frame*>(samples[i]);
      if (f->data._length == 0) {
        continue;
      }
      const auto* p = reinterpret_cast<const std::byte*>(f->data._buffer);
      batch_.emplace_back(p, p + f->data._length);
    }
    if (n > 0) {
      dds_return_loan(reader_.get(), samples, n);
    }
    return {};
  }

  TopicEnds ends_;
  Entity reader_;
  Entity waitset_;
  Entity cond_;
  bool seen_alive_ = false;
  std::vector<std::vector<std::byte>> batch_;
  std::size_t next_ = 0;
};

class DdsConnectorImpl final : public Connector {
 public:
  Transport transport() const override { return Transport::kDds; }

  core::Result<std::unique_ptr<LinkWriter>> OpenWriter(const LinkSpec& spec) override {
    auto ends = MakeTopic(spec);
    if (!ends.ok()) {
      return ends.error();
    }
    Qos qos;
    dds::ApplyLinkQos(spec, qos);
    const dds_entity_t w = dds_create_writer(ends->participant->get(), ends->topic.get(), qos.get(), nullptr);
    if (w < 0) {
      return core::Error{fmt::format("dds_create_writer {}: {}", spec.name, RetcodeName(w))};
    }
    return std::unique_ptr<LinkWriter>(
        new DdsWriter(std::move(ends).value(), Entity(w), spec.max_message_bytes, spec.send_timeout_ns));
  }

  core::Result<std::unique_ptr<LinkReader>> OpenReader(const LinkSpec& spec, WaitMode /*wait*/) override {
    auto ends = MakeTopic(spec);
    if (!ends.ok()) {
      return ends.error();
    }
    Qos qos;
    dds::ApplyLinkQos(spec, qos);
    const dds_entity_t r = dds_create_reader(ends->participant->get(), ends->topic.get(), qos.get(), nullptr);
    if (r < 0) {
      return core::Error{fmt::format("dds_create_reader {}: {}", spec.name, RetcodeName(r))};
    }
    Entity reader(r);
    const dds_entity_t cond = dds_create_readcondition(r, DDS_ANY_STATE);
    if (cond < 0) {
      return core::Error{fmt::format("dds_create_readcondition: {}", RetcodeName(cond))};
    }
    Entity c(cond);
    const dds_entity_t ws = dds_create_waitset(ends->participant->get());
    if (ws < 0) {
      return core::Error{fmt::format("dds_create_waitset: {}", RetcodeName(ws))};
    }
    Entity waitset(ws);
    const dds_return_t rc = dds_waitset_attach(ws, cond, 0);
    if (rc != DDS_RETCODE_OK) {
      return core::Error{fmt::format("dds_waitset_attach: {}", RetcodeName(rc))};
    }
    return std::unique_ptr<LinkReader>(
        new DdsReader(std::move(ends).value(), std::move(reader), std::move(waitset), std::move(c)));
  }
};

}  // namespace

std::string DdsTopicName(std::string_view link_name) {
  std::string s = "fast_hydra_";
  for (char ch : link_name) {
    const bool ok =
        (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_';
    s.push_back(ok ? ch : '_');
  }
  return s;
}

Connector& DdsConnector() {
  static DdsConnectorImpl c;
  return c;
}

}  // namespace fast::hydra
