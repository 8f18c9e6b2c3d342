#include "fast/devices/star_tracker.h"

#include <fmt/format.h>

#include <numbers>

#include "fast/math/rotation.h"

namespace fast::devices {

namespace {
constexpr double kArcsec = std::numbers::pi / (180.0 * 3600.0);
}

core::Result<std::shared_ptr<StarTracker>> StarTracker::Create(const dynamics::Model& m,
                                                               const StarTrackerParams& p) {
  auto node = ResolveConfig("star tracker", p.config, m);
  if (!node.ok()) return node.error();
  ParamChecker pc("star tracker", p.config.name);
  pc.AtLeast("cross_boresight_noise_arcsec", p.cross_boresight_noise_arcsec, 0);
  pc.AtLeast("about_boresight_noise_arcsec", p.about_boresight_noise_arcsec, 0);
  pc.Require(p.bias_arcsec.allFinite(), "bias_arcsec", "must be finite");
  for (size_t i = 0; i < p.outages.size(); ++i)
    pc.Require(
        p.outages[i].start < p.outages[i].end, fmt::format("outages[{}]", i),
        fmt::format("needs start < end (got {} ns, {} ns)", p.outages[i].start.ns, p.outages[i].end.ns));
  if (!pc.ok()) return pc.error();
  return std::shared_ptr<StarTracker>(new StarTracker(p, *node));
}

StarTracker::StarTracker(const StarTrackerParams& p, int node)
    : Device(p.config, node),
      p_(p),
      sigma_rad_(Vec3(p.cross_boresight_noise_arcsec, p.cross_boresight_noise_arcsec,
                      p.about_boresight_noise_arcsec) *
                 kArcsec),
      bias_rad_(p.bias_arcsec * kArcsec),
      rng_({p.config.run_seed, p.config.spacecraft_id, p.config.device_id}) {}

core::Status StarTracker::ScheduleFault(const Fault& f) {
  return AddFault("star tracker", f, {FaultKind::kDropout, FaultKind::kNoiseIncrease, FaultKind::kBiasStep});
}

bool StarTracker::Sample(const integrate::MultibodySystem& sys, std::int64_t tick) {
  const core::SimTime t = core::kTick * tick;
  const FaultEffects fx = EvaluateFaults(t);
  for (const OutageWindow& w : p_.outages)
    if (t >= w.start && t < w.end) return false;
  if (fx.dropout) return false;
  const auto z0 = rng_.Normals(static_cast<std::uint64_t>(tick), 0);
  const auto z1 = rng_.Normals(static_cast<std::uint64_t>(tick), 1);
  const Vec3 err =
      bias_rad_ + fx.bias_step + fx.noise_factor * sigma_rad_.cwiseProduct(Vec3(z0[0], z0[1], z1[0]));
  const dynamics::Transform T_WN = dynamics::NodePose(sys.model(), sys.workspace(), sys.state(), node_);
  const math::Vec4 q = math::RotToQuat(T_WN.R * math::RotFromVector(err));
  s_.sample.tick = tick;
  s_.sample.time = t;
  for (int i = 0; i < 4; ++i) s_.sample.q_WS[i] = q[i];
  return true;
}

}  // namespace fast::devices
