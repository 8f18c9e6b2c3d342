// Internals shared by the scenario layer's sources (not installed, not for users).
#pragma once

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fast/scenario/reader.h"

namespace fast::scenario::detail {

// One file's node seen by a view. YAML::Node's assignment writes through to the node it refers to
// (reference semantics): a Layer rebinds instead, so copies never alter a document.
struct Layer {
  Layer() = default;
  Layer(const Layer&) = default;
  Layer& operator=(const Layer& o) {
    node.reset(o.node);
    file = o.file;
    path = o.path;
    line = o.line;
    column = o.column;
    return *this;
  }
  YAML::Node node;
  std::shared_ptr<const std::string> file;
  std::string path;
  int line = 0, column = 0;  // 1-based position to report
};

// The keys asked of one mapping (shared by every view of it).
struct MapKeys {
  std::vector<std::string> asked;
  bool any = false;  // free-form: no check
  std::vector<Layer> layers;
};

struct Context {
  std::vector<Diagnostic> diags;
  std::map<std::string, std::shared_ptr<MapKeys>> maps;
  std::vector<std::string> file_order;  // files in order of first appearance (sorting)
  void Add(Diagnostic d);
  void Report(const Layer& at, const std::string& key, const std::string& message);
  std::shared_ptr<MapKeys> Intern(const std::vector<Layer>& layers);
  void CheckUnknownKeys();
  std::vector<Diagnostic> Sorted() const;
};

struct ViewData {
  std::shared_ptr<Context> ctx;
  std::vector<Layer> layers;  // bottom (base) .. top (override); empty: absent
  Layer at;                   // absent: the mapping that lacks the key, with this view's path
  std::shared_ptr<MapKeys> keys;
  const Layer& top() const { return layers.empty() ? at : layers.back(); }
};

struct Access {
  static const ViewData* Data(const View& v) { return v.d_.get(); }
  static View Make(std::shared_ptr<const ViewData> d) { return View(std::move(d)); }
  static std::shared_ptr<Context> Ctx(const Document& d) { return d.ctx_; }
  // A view of `top` laid over `base` (a device entry and a scenario's override of it), reporting
  // into doc's diagnostics. Mappings merge key by key; any other value of top replaces base's.
  static View Overlay(const View& base, const View& top, const Document& doc);
  // The same node reporting into doc (to re-read a vehicle file's entry during a scenario load).
  static View Rebind(const View& v, const Document& doc);
};

// One step of a key path in core::Error's convention: a mapping key, or (key empty) item `index`.
struct KeyStep {
  std::string key;
  int index = -1;
};
// "bodies[3].joint" -> bodies, [3], joint. A malformed index ends the path there.
std::vector<KeyStep> SplitKey(std::string_view path);

// The key, in a clock mapping, of the SclkParams member Sclk::Create's Error::key names (as
// ClockSpec::ToSclkParams fills it; steps keep their order): "drift_ppm", "jitter_us",
// "steps[i].at_s", ...; "" (the mapping itself) for a member no key sets.
std::string ClockKey(const std::string& sclk_key);
// The key, in a fault entry, of the devices::Fault member a refusal's Error::key names (as
// FaultSpec::ToFault fills it): "factor", "value", "kind", "at_s" (start), "until_s" (end); ""
// (the entry) for any other.
std::string FaultKey(const std::string& fault_key);
// The key, in an isc entry, of the isc::LinkParams member LinkParams::Check's Error::key names (as
// IscLinks::ToLinkParams fills it): "delay_ms", "jitter_ms", "delay_bursts[i].extra_ms",
// "data_rate_bps", ... (the same name where the entry has it); "" (the entry) for a member no key
// sets.
std::string IscKey(const std::string& link_key);

// Round-trip decimal text of a double ("0.1", "1e-05").
inline std::string Num(double v) {
  return fmt::format("{}", v);
}

// Emits a Tree (free-form parameters) and a YAML node as given.
void EmitTree(YAML::Emitter& out, const Tree& t);
void EmitNode(YAML::Emitter& out, const YAML::Node& n);
// The merged content of a view (all layers) as a YAML node.
YAML::Node Merged(const View& v);

}  // namespace fast::scenario::detail
