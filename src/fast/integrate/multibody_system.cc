#include "fast/integrate/multibody_system.h"

#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <tuple>

namespace fast::integrate {

using dynamics::Loads;
using dynamics::State;

MultibodySystem::MultibodySystem(const dynamics::Model& model)
    : model_(model),
      ws_(model),
      state_(State::Zero(model)),
      eval_(State::Zero(model)),
      inputs_(model),
      eval_loads_(model),
      x_(Eigen::VectorXd::Zero(model.nq() + model.nu())),
      xdot_scratch_(Eigen::VectorXd::Zero(model.nq() + model.nu())) {
  x_.head(model.nq()) = state_.q;
  Refresh();
}

int MultibodySystem::AddContinuousModel(std::shared_ptr<const ContinuousModel> m) {
  const int offset = static_cast<int>(x_.size());
  const int n = m->num_states();
  Eigen::VectorXd x(offset + n);
  x.head(offset) = x_;
  m->InitialState({x.data() + offset, size_t(n)});
  x_ = std::move(x);
  xdot_scratch_.resize(x_.size());
  models_.push_back({std::move(m), offset, n});
  Refresh();
  return offset;
}

void MultibodySystem::SetState(const State& s) {
  FAST_CHECK(s.q.size() == model_.nq() && s.u.size() == model_.nu(), "state of the wrong size");
  x_.head(model_.nq()) = s.q;
  x_.segment(model_.nq(), model_.nu()) = s.u;
  dynamics::NormalizeQuaternions(model_, x_.head(model_.nq()));
  Refresh();
}

void MultibodySystem::SetModelStates(int offset, std::span<const double> v) {
  std::copy(v.begin(), v.end(), x_.data() + offset);
  Refresh();
}

void MultibodySystem::SetInputs(const Loads& loads) {
  if (loads == inputs_) return;
  inputs_ = loads;
  ++epoch_;
  Refresh();  // accelerations at the current state under the new inputs
}

void MultibodySystem::NotifyInputsChanged() {
  ++epoch_;
  Refresh();
}

core::Status MultibodySystem::Advance(Integrator& integrator, core::SimTime dt) {
  core::Status s = integrator.Advance(*this, time_.seconds(), dt.seconds(), x_);
  if (!s.ok()) return s;
  time_ += dt;
  Refresh();
  return {};
}

void MultibodySystem::Refresh() {
  RefreshAt(time_.seconds());
}

void MultibodySystem::RefreshAt(double t) {
  cached_t_ = t;
  cached_epoch_ = epoch_;
  Evaluate(cached_t_, x_.data(), xdot_scratch_.data());
  state_.q = eval_.q;
  state_.u = eval_.u;
}

void MultibodySystem::Evaluate(double t, const double* x, double* xdot) {
  const int nq = model_.nq(), nu = model_.nu();
  eval_.q = Eigen::Map<const Eigen::VectorXd>(x, nq);
  eval_.u = Eigen::Map<const Eigen::VectorXd>(x + nq, nu);
  dynamics::NormalizeQuaternions(model_, eval_.q);
  bool model_loads = false;
  for (const Entry& e : models_) model_loads = model_loads || e.model->HasLoads();
  if (model_loads) {
    dynamics::ForwardKinematics(model_, eval_, ws_);
    eval_loads_ = inputs_;
    for (const Entry& e : models_) {
      if (!e.model->HasLoads()) continue;
      const ModelContext ctx{t, model_, eval_, ws_, {x + e.offset, size_t(e.n)}};
      e.model->AddLoads(ctx, eval_loads_);
    }
    dynamics::ForwardDynamicsAfterKinematics(model_, eval_, eval_loads_, ws_);
  } else {
    dynamics::ForwardDynamics(model_, eval_, inputs_, ws_);
  }
  dynamics::CoordinateRates(model_, eval_, ws_);
  // q rates from the unnormalised coordinates, so the quaternion-norm stabilisation sees them.
  Eigen::Map<Eigen::VectorXd>(xdot, nq) = ws_.qdot;
  Eigen::Map<Eigen::VectorXd>(xdot + nq, nu) = ws_.udot;
  for (const Entry& e : models_) {
    const ModelContext ctx{t, model_, eval_, ws_, {x + e.offset, size_t(e.n)}};
    e.model->Derivatives(ctx, {xdot + e.offset, size_t(e.n)});
  }
}

void MultibodySystem::Derivative(double t, const double* x, double* xdot) {
  // An integrator's first evaluation of a step is at the state Refresh just evaluated.
  const size_t n = static_cast<size_t>(x_.size());
  if (t == cached_t_ && epoch_ == cached_epoch_ && std::equal(x, x + n, x_.data())) {
    std::copy(xdot_scratch_.data(), xdot_scratch_.data() + n, xdot);
    return;
  }
  Evaluate(t, x, xdot);
}

void MultibodySystem::Project(double* x) {
  dynamics::NormalizeQuaternions(model_, Eigen::Map<Eigen::VectorXd>(x, model_.nq()));
}

namespace {

static_assert(sizeof(dynamics::Vec6) == 6 * sizeof(double), "node wrenches are stored as doubles");

void PutWrenches(core::StateWriter& w, const std::vector<dynamics::Vec6>& v) {
  w.PutSpan(std::span<const double>(v.empty() ? nullptr : v.front().data(), 6 * v.size()));
}

void GetWrenches(core::StateReader& r, std::vector<dynamics::Vec6>& v, const char* what) {
  r.GetSpan(std::span<double>(v.empty() ? nullptr : v.front().data(), 6 * v.size()), what);
}

}  // namespace

SystemData MultibodySystem::data() const {
  return {models_.size(), x_, time_, epoch_, cached_t_, inputs_};
}

namespace {
// "system: x: 13 elements where the model has 14" (as StateReader::GetSpan words it).
std::string SizeError(const char* what, std::size_t n, std::size_t model) {
  return fmt::format("system: {}: {} elements where the model has {}", what, n, model);
}
}  // namespace

core::Status MultibodySystem::CheckData(const SystemData& s) const {
  if (s.models != models_.size())
    return core::Error{
        fmt::format("system: {} continuous models in the state where it has {}", s.models, models_.size())};
  const auto sizes = [](const Eigen::VectorXd& v) { return static_cast<std::size_t>(v.size()); };
  if (s.x.size() != x_.size()) return core::Error{SizeError("x", sizes(s.x), sizes(x_))};
  if (s.inputs.tau.size() != inputs_.tau.size())
    return core::Error{SizeError("inputs.tau", sizes(s.inputs.tau), sizes(inputs_.tau))};
  if (s.inputs.udot_prescribed.size() != inputs_.udot_prescribed.size())
    return core::Error{
        SizeError("inputs.udot_prescribed", sizes(s.inputs.udot_prescribed), sizes(inputs_.udot_prescribed))};
  for (auto [theirs, mine, what] : {std::tuple{&s.inputs.wrench_N, &inputs_.wrench_N, "inputs.wrench_N"},
                                    std::tuple{&s.inputs.wrench_B, &inputs_.wrench_B, "inputs.wrench_B"},
                                    std::tuple{&s.inputs.wrench_W, &inputs_.wrench_W, "inputs.wrench_W"}})
    if (theirs->size() != mine->size())
      return core::Error{SizeError(what, 6 * theirs->size(), 6 * mine->size())};
  return {};
}

core::Status MultibodySystem::set_data(const SystemData& s) {
  if (auto st = CheckData(s); !st.ok()) return st;
  x_ = s.x;
  time_ = s.time;
  epoch_ = s.epoch;
  inputs_ = s.inputs;
  RefreshAt(s.cached_t);
  return {};
}

void MultibodySystem::Save(core::StateWriter& w) const {
  w.Tag("MBSY", "");
  w.Put<std::uint64_t>(models_.size());
  w.PutSpan(std::span<const double>(x_.data(), static_cast<std::size_t>(x_.size())));
  w.Put(time_);
  w.Put(epoch_);
  w.Put(cached_t_);
  w.PutSpan(std::span<const double>(inputs_.tau.data(), static_cast<std::size_t>(inputs_.tau.size())));
  w.PutSpan(std::span<const double>(inputs_.udot_prescribed.data(),
                                    static_cast<std::size_t>(inputs_.udot_prescribed.size())));
  PutWrenches(w, inputs_.wrench_N);
  PutWrenches(w, inputs_.wrench_B);
  PutWrenches(w, inputs_.wrench_W);
  w.Put<std::uint8_t>(inputs_.has_node_wrenches ? 1 : 0);
}

void MultibodySystem::Load(core::StateReader& r) {
  if (!r.Expect("MBSY", "")) return;
  const auto n = r.Get<std::uint64_t>();
  if (r.ok() && n != models_.size())
    return r.Fail(
        fmt::format("system: {} continuous models in the checkpoint where it has {}", n, models_.size()));
  SystemData s = data();  // the sizes the model fixes
  r.GetSpan(std::span<double>(s.x.data(), static_cast<std::size_t>(s.x.size())), "system: x");
  r.Get(s.time);
  r.Get(s.epoch);
  r.Get(s.cached_t);
  Loads& in = s.inputs;
  r.GetSpan(std::span<double>(in.tau.data(), static_cast<std::size_t>(in.tau.size())), "system: inputs.tau");
  r.GetSpan(std::span<double>(in.udot_prescribed.data(), static_cast<std::size_t>(in.udot_prescribed.size())),
            "system: inputs.udot_prescribed");
  GetWrenches(r, in.wrench_N, "system: inputs.wrench_N");
  GetWrenches(r, in.wrench_B, "system: inputs.wrench_B");
  GetWrenches(r, in.wrench_W, "system: inputs.wrench_W");
  in.has_node_wrenches = r.Get<std::uint8_t>() != 0;
  if (!r.ok()) return;
  if (auto st = set_data(s); !st.ok()) r.Fail(st.message());
}

}  // namespace fast::integrate
