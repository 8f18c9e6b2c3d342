// Checkpoints of the multibody system and the integrators: a run saved at tick N and loaded into a
// freshly built system and integrator continues bit for bit as the uninterrupted run, for Euler and
// RK4 (split steps), CVODE Adams and BDF (the checkpoint right after an input change, right before
// one, and long after one), and corrupt checkpoints fail Load with a message naming the part.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstring>
#include <ostream>
#include <random>
#include <vector>

#include "fast/integrate/multibody_system.h"
#include "test_models.h"

namespace fast::integrate {
namespace {

using core::StateReader;
using core::StateWriter;
using dynamics::Model;

Model Tree() {
  dynamics::testing::RandomTreeOptions o;
  o.bodies = 6;
  auto r = dynamics::testing::RandomTree(11, o).Compile();
  EXPECT_TRUE(r.ok());
  return std::move(r).value();
}

// A first-order actuator with its own state and a command set between steps (as a device's):
// x' = (command - x) / tau, x applied as a generalised force on coordinate 0.
class Lag final : public ContinuousModel {
 public:
  explicit Lag(std::shared_ptr<double> command) : command_(std::move(command)) {}
  std::string name() const override { return "lag"; }
  int num_states() const override { return 1; }
  void InitialState(std::span<double> x) const override { x[0] = 0.05; }
  void AddLoads(const ModelContext& ctx, dynamics::Loads& loads) const override { loads.tau[0] += ctx.x[0]; }
  void Derivatives(const ModelContext& ctx, std::span<double> xdot) const override {
    xdot[0] = (*command_ - ctx.x[0]) / 0.05;
  }

 private:
  std::shared_ptr<double> command_;
};

IntegratorOptions Options(const std::string& method, const std::string& lmm = "adams", double max_step = 0) {
  IntegratorOptions o;
  o.method = method;
  o.cvode_method = lmm;
  o.max_step = max_step;
  o.rtol = 1e-9;
  o.atol = 1e-11;
  return o;
}

// One run's objects, built the same way every time (as a resumed run rebuilds them).
struct World {
  World(const Model& m, const IntegratorOptions& o, bool with_lag = true) : sys(m) {
    if (with_lag) sys.AddContinuousModel(std::make_shared<Lag>(command));
    std::mt19937 rng(5);
    sys.SetState(dynamics::testing::RandomState(m, rng, 0.3));
    auto r = MakeIntegrator(o);
    EXPECT_TRUE(r.ok());
    integ = std::move(r).value();
  }
  // The inputs change at these ticks, through SetInputs or the lag's command.
  void Inputs(std::int64_t k) {
    if (k == 100 || k == 399 || k == 800) {
      dynamics::Loads l = sys.inputs();
      l.tau[1] += 0.2;
      l.wrench_W[0].tail<3>() += math::Vec3(0.1, -0.3, 0.2);
      l.has_node_wrenches = true;
      sys.SetInputs(l);
    }
    if (k == 250 || k == 420) {
      *command += 0.7;
      sys.NotifyInputsChanged();
    }
  }
  // Ticks [from, to): inputs, then a 1 ms advance; the state after each is appended to `trace`.
  void Run(std::int64_t from, std::int64_t to, std::vector<double>& trace) {
    for (std::int64_t k = from; k < to; ++k) {
      Inputs(k);
      ASSERT_TRUE(sys.Advance(*integ, core::kTick).ok()) << "tick " << k;
      trace.insert(trace.end(), sys.x().begin(), sys.x().end());
      for (int i = 0; i < sys.model().nu(); ++i) trace.push_back(sys.workspace().udot[i]);
    }
  }
  void Save(StateWriter& w) const {
    w.Put(*command);  // the lag's own input, which a device's Load would restore
    sys.Save(w);
    integ->Save(w);
  }
  void Load(StateReader& r) {
    r.Get(*command);
    sys.Load(r);
    integ->Load(r);
  }

  std::shared_ptr<double> command = std::make_shared<double>(0.0);
  MultibodySystem sys;
  std::unique_ptr<Integrator> integ;
};

void ExpectSameBits(const std::vector<double>& a, const std::vector<double>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i], &b[i], sizeof(double)) != 0) {
      ADD_FAILURE() << "first difference at value " << i << ": " << fmt::format("{:a} vs {:a}", a[i], b[i]);
      return;
    }
  }
}

void ExpectSameStats(const Integrator& a, const Integrator& b) {
  EXPECT_EQ(a.stats().steps, b.stats().steps);
  EXPECT_EQ(a.stats().rhs_evals, b.stats().rhs_evals);
  EXPECT_EQ(a.stats().reinits, b.stats().reinits);
}

struct Case {
  const char* name;
  IntegratorOptions options;
  std::int64_t checkpoint;
};

void PrintTo(const Case& c, std::ostream* os) {
  *os << c.name << " (checkpoint at tick " << c.checkpoint << ")";
}

class Resume : public ::testing::TestWithParam<Case> {};

// Run A to tick N, save; build B afresh, load; both run to tick 1000: every state and acceleration
// is the same to the bit, and so are the stats and the final checkpoints.
TEST_P(Resume, ContinuesBitForBit) {
  const Model m = Tree();
  const Case& c = GetParam();
  World a(m, c.options), b(m, c.options);
  std::vector<double> before, ta, tb;
  a.Run(0, c.checkpoint, before);
  StateWriter w;
  a.Save(w);
  StateReader r(w.bytes());
  b.Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r.remaining(), 0u);
  {
    StateWriter again;  // a loaded, not yet advanced, integrator saves what it loaded
    b.Save(again);
    EXPECT_EQ(again.bytes(), w.bytes());
  }
  ExpectSameStats(*a.integ, *b.integ);
  a.Run(c.checkpoint, 1000, ta);
  b.Run(c.checkpoint, 1000, tb);
  ExpectSameBits(ta, tb);
  ExpectSameStats(*a.integ, *b.integ);
  StateWriter wa, wb;
  a.Save(wa);
  b.Save(wb);
  EXPECT_EQ(wa.bytes(), wb.bytes());
}

// Inputs change at ticks 100, 250, 399, 420 and 800: 400 is right after a change (the history is
// one call long), 420 right before one (the first advance after Load restarts), 700 long after one
// (280 calls since the last start).
INSTANTIATE_TEST_SUITE_P(Integrators, Resume,
                         ::testing::Values(Case{"euler", Options("euler", "adams", 2.5e-4), 400},
                                           Case{"rk4", Options("rk4", "adams", 3e-4), 400},
                                           Case{"rk4_one_step", Options("rk4"), 700},
                                           Case{"adams_after_change", Options("cvode", "adams"), 400},
                                           Case{"adams_before_change", Options("cvode", "adams"), 420},
                                           Case{"adams_long_after", Options("cvode", "adams"), 700},
                                           Case{"bdf_after_change", Options("cvode", "bdf"), 400},
                                           Case{"bdf_before_change", Options("cvode", "bdf"), 420},
                                           Case{"bdf_long_after", Options("cvode", "bdf"), 700}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

// The same through the plain data: B given A's SystemData and IntegratorState continues bit for bit,
// its checkpoint bytes are A's, and the copies are independent of A.
TEST_P(Resume, ACopyOfTheStateContinuesBitForBit) {
  const Model m = Tree();
  const Case& c = GetParam();
  World a(m, c.options), b(m, c.options);
  std::vector<double> before, ta, tb;
  a.Run(0, c.checkpoint, before);
  SystemData sd = a.sys.data();
  IntegratorState is = a.integ->state();
  *b.command = *a.command;
  ASSERT_TRUE(b.sys.set_data(sd).ok());
  ASSERT_TRUE(b.integ->set_state(is).ok());
  StateWriter wa0, wb0;
  a.Save(wa0);
  b.Save(wb0);
  EXPECT_EQ(wa0.bytes(), wb0.bytes());
  sd.x[0] += 1;  // the copies are not the systems'
  is.stats.steps = -5;
  is.history.x_last.clear();
  StateWriter wa1;
  a.Save(wa1);
  EXPECT_EQ(wa1.bytes(), wa0.bytes());
  a.Run(c.checkpoint, 1000, ta);
  b.Run(c.checkpoint, 1000, tb);
  ExpectSameBits(ta, tb);
  ExpectSameStats(*a.integ, *b.integ);
}

// The replay starts CVODE with CVodeInit where the uninterrupted run restarted it with CVodeReInit:
// the two starts take the same steps. A restarts at tick 300 (an input change) after 300 ticks of
// history; B is the same system at that instant with a new integrator.
TEST(CvodeStarts, InitAndReInitTakeTheSameSteps) {
  const Model m = Tree();
  for (const char* lmm : {"adams", "bdf"}) {
    SCOPED_TRACE(lmm);
    World a(m, Options("cvode", lmm)), b(m, Options("cvode", lmm));
    std::vector<double> before, ta, tb;
    a.Run(0, 300, before);
    dynamics::Loads l = a.sys.inputs();
    l.tau[2] -= 0.4;
    a.sys.SetInputs(l);
    StateWriter w;
    w.Put(*a.command);
    a.sys.Save(w);
    StateReader r(w.bytes());
    r.Get(*b.command);
    b.sys.Load(r);
    ASSERT_TRUE(r.ok()) << r.error();
    const long reinits = a.integ->stats().reinits;
    a.Run(300, 800, ta);
    b.Run(300, 800, tb);
    EXPECT_EQ(a.integ->stats().reinits, reinits + 3);  // ticks 300, 399 and 420
    ExpectSameBits(ta, tb);
  }
}

TEST(CvodeResume, AReplayThatDiffersFromTheSavedRunIsAnError) {
  const Model m = Tree();
  World a(m, Options("cvode", "bdf")), b(m, Options("cvode", "bdf"));
  std::vector<double> trace;
  a.Run(0, 700, trace);
  StateWriter w;
  a.Save(w);
  // The checkpoint ends with CVODE's step and evaluation counts since its start; claim one step more.
  auto bytes = w.bytes();
  long steps = 0, rhs = 0;
  std::memcpy(&steps, bytes.data() + bytes.size() - 16, 8);
  std::memcpy(&rhs, bytes.data() + bytes.size() - 8, 8);
  const long more = steps + 1;
  std::memcpy(bytes.data() + bytes.size() - 16, &more, 8);
  StateReader r(bytes);
  b.Load(r);
  ASSERT_TRUE(r.ok()) << r.error();
  b.Inputs(700);
  const core::Status s = b.sys.Advance(*b.integ, core::kTick);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(),
            fmt::format("cvode: the replay of the restored history gave {} steps and {} evaluations "
                        "where the saved run took {} and {}",
                        steps, rhs, more, rhs));
}

TEST(CheckpointErrors, TruncatedOrForeignCheckpointsFailWithTheirMessage) {
  const Model m = Tree();
  World a(m, Options("cvode", "adams"));
  std::vector<double> trace;
  a.Run(0, 50, trace);
  StateWriter w;
  a.sys.Save(w);
  const std::size_t sys_bytes = w.size();
  a.integ->Save(w);
  {
    // Cut inside the last value (the CVODE count of evaluations).
    World b(m, Options("cvode", "adams"));
    StateReader r(std::span<const std::uint8_t>(w.bytes().data(), w.size() - 3));
    b.sys.Load(r);
    b.integ->Load(r);
    EXPECT_FALSE(r.ok());
    EXPECT_EQ(r.error(), fmt::format("truncated: 8 bytes needed at byte {}, 5 left", w.size() - 8));
  }
  {
    // A checkpoint of an RK4 integrator read by CVODE.
    World b(m, Options("rk4"));
    StateWriter w4;
    b.integ->Save(w4);
    World c(m, Options("cvode", "adams"));
    StateReader r(w4.bytes());
    c.integ->Load(r);
    EXPECT_EQ(r.error(), "at byte 0: found part 'RK4 ' , expected 'CVOD' ");
  }
  {
    // A system without the lag model.
    World b(m, Options("cvode", "adams"), false);
    StateReader r(w.bytes());
    b.sys.Load(r);
    EXPECT_EQ(r.error(), "system: 1 continuous models in the checkpoint where it has 0");
  }
  {
    // Another model with the same number of continuous models.
    dynamics::testing::RandomTreeOptions o;
    o.bodies = 4;
    const Model other = dynamics::testing::RandomTree(11, o).Compile().value();
    World b(other, Options("cvode", "adams"));
    StateReader r(std::span<const std::uint8_t>(w.bytes().data(), sys_bytes));
    b.sys.Load(r);
    EXPECT_EQ(r.error(),
              fmt::format("system: x: {} elements where the model has {}", a.sys.size(), b.sys.size()));
  }
}

// Plain data that does not fit is refused, naming the part, and changes nothing.
TEST(StateErrors, AStateThatDoesNotFitIsRefused) {
  const Model m = Tree();
  World a(m, Options("cvode", "adams")), rk4(m, Options("rk4")), bare(m, Options("cvode", "adams"), false);
  std::vector<double> before;
  a.Run(0, 300, before);
  EXPECT_EQ(rk4.integ->set_state(a.integ->state()).message(), "integrator 'rk4': refused a state of 'cvode'");
  IntegratorState is = a.integ->state();
  ASSERT_TRUE(is.has_history);
  is.history.start_x.pop_back();
  EXPECT_EQ(bare.integ->set_state(is).message(),
            fmt::format("cvode: a history of {} states started from {}", is.history.x_last.size(),
                        is.history.x_last.size() - 1));
  is = a.integ->state();
  is.history.start_tout = is.history.start_t;
  EXPECT_EQ(bare.integ->set_state(is).message(),
            fmt::format("cvode: a history started at {} s, first to {} s, last to {} s", is.history.start_t,
                        is.history.start_t, is.history.t_last));
  EXPECT_EQ(bare.sys.set_data(a.sys.data()).message(),
            "system: 1 continuous models in the state where it has 0");
  SystemData sd = a.sys.data();
  sd.inputs.tau.conservativeResize(sd.inputs.tau.size() + 1);
  EXPECT_EQ(rk4.sys.set_data(sd).message(),
            fmt::format("system: inputs.tau: {} elements where the model has {}", sd.inputs.tau.size(),
                        sd.inputs.tau.size() - 1));
  StateWriter w0, w1;
  bare.Save(w0);
  EXPECT_FALSE(bare.integ->set_state(IntegratorState{}).ok());
  bare.Save(w1);
  EXPECT_EQ(w0.bytes(), w1.bytes());
}

}  // namespace
}  // namespace fast::integrate
