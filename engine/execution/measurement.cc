#include "engine/execution/measurement.h"

#include <chrono>
#include <stdexcept>

#include "engine/execution/reality_world.h"
#include "engine/stones/stone.h"

namespace cairn::execution {

MeasuredScene TruthMeasurement::Measure(const RealityWorld& reality,
                                        const std::vector<Eigen::Isometry3d>& priors,
                                        std::uint64_t seed) {
  if (priors.size() != static_cast<size_t>(reality.stone_count())) {
    throw std::invalid_argument("TruthMeasurement: one prior per stone needed");
  }
  const auto started = std::chrono::steady_clock::now();
  MeasuredScene scene;
  for (int i = 0; i < reality.stone_count(); ++i) {
    // One stream per (seed, stone): a stone's error does not depend on the others.
    planning::CandidateRandom random =
        planning::CandidateRandom::FromKeys({seed, 0x5E4503ULL, static_cast<uint64_t>(i)});
    MeasuredStone stone;
    stone.index = i;
    stone.id = reality.stone(i).id;
    stone.found = true;
    stone.score = 1.0;
    stone.mesh_pose =
        PerturbPose(reality.TrueMeshPose(i), noise_, random, reality.stone(i).mass.center_of_mass);
    scene.stones.push_back(stone);
  }
  scene.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return scene;
}

OffsetMeasurement::OffsetMeasurement(std::unique_ptr<SceneMeasurement> inner,
                                     std::map<std::string, Eigen::Vector3d> offsets)
    : inner_(std::move(inner)), offsets_(std::move(offsets)) {
  if (!inner_) throw std::invalid_argument("OffsetMeasurement: no inner measurement");
}

MeasuredScene OffsetMeasurement::Measure(const RealityWorld& reality,
                                         const std::vector<Eigen::Isometry3d>& priors,
                                         std::uint64_t seed) {
  MeasuredScene scene = inner_->Measure(reality, priors, seed);
  for (MeasuredStone& stone : scene.stones) {
    const auto offset = offsets_.find(stone.id);
    if (offset != offsets_.end() && stone.found) stone.mesh_pose.translation() += offset->second;
  }
  return scene;
}

planning::StackState BeliefStack(const std::vector<BelievedStackStone>& stack) {
  planning::StackState state;
  for (const BelievedStackStone& s : stack) {
    const Eigen::Isometry3d motion = s.measured_mesh_pose * s.planned_mesh_pose.inverse();
    state.stones.push_back(planning::StackStone{
        s.pool_index, s.measured_mesh_pose, s.planned_support.Moved(motion), {}});
  }
  return state;
}

}  // namespace cairn::execution
