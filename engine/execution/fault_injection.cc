#include "engine/execution/fault_injection.h"

#include <cmath>
#include <stdexcept>

#include "engine/core/error.h"
#include "engine/execution/reality_world.h"
#include "engine/planning/random.h"
#include "engine/stones/stone.h"

namespace cairn::execution {
namespace {

// A hole as large as a depth camera's dropout over a dark, wet or glossy
// stone face: 10 cm across the frame's centre of interest is larger than
// any stone of the library, so the stone under it is not seen at all.
constexpr double kHoleRadius = 0.10;
// The hole's centre wanders this far (m) from the stone placed last.
constexpr double kHoleWander = 0.03;
// A far measurement: 5 cm is 2.5 times the judge's placed tolerance (2 cm)
// and far beyond any sensor's noise, the size of a calibration slip or a
// detection snapped to the wrong stone.
constexpr double kFarOffset = 0.05;

// The stone that moved most since `before` (every stone's centre of mass
// then): the one placed since. Without a `before`, the highest.
int MovedMost(const RealityWorld& reality, const std::vector<Eigen::Vector3d>& before) {
  int most = -1;
  double most_moved = -1.0;
  for (int i = 0; i < reality.stone_count(); ++i) {
    const Eigen::Vector3d com = reality.TrueCenterOfMass(i);
    const double moved = before.size() == static_cast<size_t>(reality.stone_count())
                             ? (com - before[static_cast<size_t>(i)]).norm()
                             : com.z();
    if (moved > most_moved) {
      most = i;
      most_moved = moved;
    }
  }
  return most;
}

void Miss(MeasuredStone& stone, const std::vector<Eigen::Isometry3d>& priors, int& missed) {
  if (!stone.found) return;
  stone.found = false;
  stone.score = 0.0;
  stone.mesh_pose = priors.at(static_cast<size_t>(stone.index));
  ++missed;
}

}  // namespace

const char* ToString(CellFault fault) {
  switch (fault) {
    case CellFault::kSlip:
      return "slip";
    case CellFault::kGraspFails:
      return "grasp-fails";
    case CellFault::kProtectiveStop:
      return "protective-stop";
    case CellFault::kConnectionDrop:
      return "connection-drop";
    case CellFault::kNoFrame:
      return "no-frame";
    case CellFault::kHole:
      return "hole";
    case CellFault::kDetectorEmpty:
      return "detector-empty";
    case CellFault::kMeasurementFar:
      return "measurement-far";
  }
  return "?";
}

const std::vector<CellFault>& AllCellFaults() {
  static const std::vector<CellFault> all{CellFault::kSlip,           CellFault::kGraspFails,
                                          CellFault::kProtectiveStop, CellFault::kConnectionDrop,
                                          CellFault::kNoFrame,        CellFault::kHole,
                                          CellFault::kDetectorEmpty,  CellFault::kMeasurementFar};
  return all;
}

bool IsSensorFault(CellFault fault) {
  return fault == CellFault::kNoFrame || fault == CellFault::kHole ||
         fault == CellFault::kDetectorEmpty || fault == CellFault::kMeasurementFar;
}

FaultInjection ParseFaultInjection(const std::string& text, std::uint64_t seed) {
  const auto fail = [&](const std::string& why) {
    throw InputError("--inject '" + text + "': " + why);
  };
  const size_t at = text.find('@');
  if (at == std::string::npos) fail("needs @PLACEMENT (e.g. slip@2)");
  FaultInjection fault;
  fault.seed = seed;
  const std::string kind = text.substr(0, at);
  bool known = false;
  std::string names;
  for (CellFault f : AllCellFaults()) {
    names += std::string(names.empty() ? "" : ", ") + ToString(f);
    if (kind == ToString(f)) {
      fault.kind = f;
      known = true;
    }
  }
  if (!known) fail("unknown fault '" + kind + "' (known: " + names + ")");
  std::string where = text.substr(at + 1);
  const size_t x = where.find('x');
  std::string count;
  if (x != std::string::npos) {
    count = where.substr(x + 1);
    where = where.substr(0, x);
  }
  const auto whole = [&](const std::string& digits, int least, const char* what) {
    if (digits.empty() || digits.size() > 6 ||
        digits.find_first_not_of("0123456789") != std::string::npos || std::stoi(digits) < least) {
      fail(std::string(what) + " must be a whole number >= " + std::to_string(least));
    }
    return std::stoi(digits);
  };
  fault.placement = whole(where, 0, "the placement");
  if (!count.empty()) {
    if (!IsSensorFault(fault.kind)) fail("xMEASUREMENTS is for sensor faults only");
    fault.measurements = whole(count, 1, "the measurements");
  }
  return fault;
}

FaultySensor::FaultySensor(std::unique_ptr<SceneMeasurement> inner,
                           std::vector<FaultInjection> faults)
    : inner_(std::move(inner)) {
  if (!inner_) throw std::invalid_argument("FaultySensor: no inner measurement");
  for (const FaultInjection& f : faults) {
    if (IsSensorFault(f.kind)) faults_.push_back(f);
  }
  fault_stone_.assign(faults_.size(), -1);
}

MeasuredScene FaultySensor::Measure(const RealityWorld& reality,
                                    const std::vector<Eigen::Isometry3d>& priors,
                                    std::uint64_t seed) {
  const int call = calls_++;
  MeasuredScene scene = inner_->Measure(reality, priors, seed);
  // The stone a fault hits is the one placed last, chosen at its first
  // measurement and kept for the measurements after it.
  const int placed_last = MovedMost(reality, last_com_);
  last_com_.clear();
  for (int i = 0; i < reality.stone_count(); ++i) last_com_.push_back(reality.TrueCenterOfMass(i));
  for (size_t k = 0; k < faults_.size(); ++k) {
    const FaultInjection& f = faults_[k];
    const int first = f.placement + 1;  // measurement 0 is the table's
    if (call < first || call >= first + f.measurements) continue;
    if (fault_stone_[k] < 0) fault_stone_[k] = placed_last;
    const int hit = fault_stone_[k];
    planning::CandidateRandom random = planning::CandidateRandom::FromKeys(
        {f.seed, 0xFA017ULL, static_cast<std::uint64_t>(f.kind), static_cast<std::uint64_t>(call)});
    switch (f.kind) {
      case CellFault::kNoFrame:
        scene.failure = "the camera returned no frame";
        scene.views.clear();
        for (MeasuredStone& stone : scene.stones) Miss(stone, priors, scene.missed);
        break;
      case CellFault::kDetectorEmpty:
        for (MeasuredStone& stone : scene.stones) Miss(stone, priors, scene.missed);
        break;
      case CellFault::kHole: {
        if (hit < 0) break;
        const double angle = random.Uniform(0.0, 2.0 * M_PI);
        const double wander = random.Uniform(0.0, kHoleWander);
        const Eigen::Vector2d centre = reality.TrueCenterOfMass(hit).head<2>() +
                                       wander * Eigen::Vector2d(std::cos(angle), std::sin(angle));
        for (MeasuredStone& stone : scene.stones) {
          const Eigen::Vector3d com =
              stone.mesh_pose * reality.stone(stone.index).mass.center_of_mass;
          if ((com.head<2>() - centre).norm() <= kHoleRadius) Miss(stone, priors, scene.missed);
        }
        break;
      }
      case CellFault::kMeasurementFar: {
        if (hit < 0) break;
        MeasuredStone& stone = scene.stones.at(static_cast<size_t>(hit));
        if (!stone.found) break;
        const double angle = random.Uniform(0.0, 2.0 * M_PI);
        stone.mesh_pose.translation() +=
            kFarOffset * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.0);
        break;
      }
      default:
        break;
    }
  }
  return scene;
}

}  // namespace cairn::execution
