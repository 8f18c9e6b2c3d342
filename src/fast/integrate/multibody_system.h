// A multibody model plus the continuous states of other models (wheels, tanks, filters), as one
// OdeSystem with state vector x = [q; u; x_model_1; x_model_2; ...].
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "fast/core/archive.h"
#include "fast/core/time.h"
#include "fast/dynamics/multibody.h"
#include "fast/integrate/integrator.h"

namespace fast::integrate {

// What a continuous model sees during a derivative evaluation.
struct ModelContext {
  double t;
  const dynamics::Model& model;
  const dynamics::State& state;
  const dynamics::Workspace& ws;  // kinematics valid; accelerations valid in Derivatives()
  std::span<const double> x;      // this model's own continuous states
};

// A model with continuous states integrated together with the dynamics.
class ContinuousModel {
 public:
  virtual ~ContinuousModel() = default;
  virtual std::string name() const = 0;
  virtual int num_states() const = 0;
  virtual void InitialState(std::span<double> x) const = 0;
  // Whether AddLoads may add anything over the coming step (a closed valve adds nothing); when no
  // model does, evaluations skip copying the loads. Constant between steps.
  virtual bool HasLoads() const { return true; }
  // Before the dynamics: add the loads that depend on the own state (a wheel's reaction torque).
  virtual void AddLoads(const ModelContext& ctx, dynamics::Loads& loads) const {
    (void)ctx;
    (void)loads;
  }
  // After the dynamics: derivatives of the own states. Must not allocate or throw.
  virtual void Derivatives(const ModelContext& ctx, std::span<double> xdot) const = 0;
};

// The mutable state of a MultibodySystem, plain data: x holds q, u and then every continuous
// model's states in the order they were added (a wheel's momentum, a thruster's tank mass: the
// devices' continuous states are here, not in the devices).
struct SystemData {
  std::uint64_t models = 0;  // continuous models added (a check: the same must be added)
  Eigen::VectorXd x;
  core::SimTime time;
  std::uint64_t epoch = 0;  // input epoch
  double cached_t = 0;      // time of the cached derivative (set_time moves time without re-evaluating)
  dynamics::Loads inputs;
};

class MultibodySystem final : public OdeSystem {
 public:
  explicit MultibodySystem(const dynamics::Model& model);

  // Registers a model's states; before the first Advance. Returns the offset of its states in x.
  int AddContinuousModel(std::shared_ptr<const ContinuousModel> m);

  const dynamics::Model& model() const { return model_; }
  core::SimTime time() const { return time_; }
  void set_time(core::SimTime t) { time_ = t; }
  // Generalised coordinates and speeds (quaternions unit-norm).
  const dynamics::State& state() const { return state_; }
  void SetState(const dynamics::State& s);
  std::span<const double> model_states(int offset, int n) const { return {x_.data() + offset, size_t(n)}; }
  void SetModelStates(int offset, std::span<const double> v);

  // Inputs held constant over an Advance; a change bumps the input epoch (CVODE restarts there).
  const dynamics::Loads& inputs() const { return inputs_; }
  void SetInputs(const dynamics::Loads& loads);
  // A continuous model's own inputs (a wheel's torque command, a valve) changed between steps: the
  // derivative at the current state is recomputed and adaptive integrators restart here.
  void NotifyInputsChanged();

  // Advances by dt with the given integrator, then refreshes kinematics and accelerations.
  core::Status Advance(Integrator& integrator, core::SimTime dt);

  // Kinematics, loads and accelerations at the current state (for sensors and telemetry).
  const dynamics::Workspace& workspace() const { return ws_; }

  // OdeSystem
  int size() const override { return static_cast<int>(x_.size()); }
  void Derivative(double t, const double* x, double* xdot) override;
  void Project(double* x) override;
  std::uint64_t input_epoch() const override { return epoch_; }
  const Eigen::VectorXd& x() const { return x_; }

  // The mutable state (a copy), and setting it into a system of the same model with the same
  // continuous models added (other sizes are refused, naming the part, and change nothing): then
  // the derivative, kinematics and accelerations are recomputed at the state, as the source held
  // them. The continuous models' own inputs (a wheel's applied torque, a valve) enter that
  // derivative: set them first (devices::DeviceSet::set_state).
  SystemData data() const;
  core::Status CheckData(const SystemData& s) const;
  core::Status set_data(const SystemData& s);
  // Checkpoints of data(): x, time, input epoch, the cached derivative's time and the inputs. Load
  // reads into a system built the same way; what set_data refuses fails the reader.
  void Save(core::StateWriter& w) const;
  void Load(core::StateReader& r);

 private:
  void Refresh();
  void RefreshAt(double t);
  void Evaluate(double t, const double* x, double* xdot);

  const dynamics::Model& model_;
  dynamics::Workspace ws_;
  dynamics::State state_, eval_;
  dynamics::Loads inputs_, eval_loads_;
  struct Entry {
    std::shared_ptr<const ContinuousModel> model;
    int offset;
    int n;
  };
  std::vector<Entry> models_;
  Eigen::VectorXd x_, xdot_scratch_;
  core::SimTime time_{};
  std::uint64_t epoch_ = 0;
  // The derivative at the current state (from Refresh), reused by the next step's first evaluation.
  double cached_t_ = 0;
  std::uint64_t cached_epoch_ = ~std::uint64_t{0};
};

}  // namespace fast::integrate
