// Writes the inputs of the `cairn render` command tests: a small generated
// stone library and a hand-stacked 4-stone plan over it (each stone resting
// on the box top of the one below; support polygons from the lowest vertices),
// so those tests do not depend on the planner's search.
//   render_plan_fixture OUT_DIR   →  OUT_DIR/library/, OUT_DIR/plan.json
#include <cmath>
#include <filesystem>
#include <iostream>

#include "engine/geometry/support_polygon.h"
#include "engine/planning/plan.h"
#include "engine/stones/stone_generator.h"
#include "engine/stones/stone_library.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace cairn;
  if (argc != 2) {
    std::cerr << "usage: render_plan_fixture OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path out = argv[1];
    fs::create_directories(out);
    stones::GenerateOptions generate;
    generate.count = 4;
    generate.seed = 5;
    generate.style = stones::StoneStyle::kLimestone;
    const stones::StoneLibrary library = stones::GenerateLibrary(generate);
    library.Save(out / "library");

    planning::Plan plan;
    plan.library = "library";  // relative: found beside the plan file
    plan.seed = 1;
    plan.requested_count = 4;
    plan.record_timing = false;
    double base = 0.0;
    std::string below = "ground";
    int step = 0;
    for (const stones::Stone& stone : library.stones()) {
      plan.stones.push_back(
          {stone.id, stone.mesh_file, stone.unit_scale, stone.mass.mass, stone.friction});
      const Eigen::Isometry3d yaw(Eigen::AngleAxisd(0.7 * step, Eigen::Vector3d::UnitZ()));
      Eigen::AlignedBox3d box;
      for (const Eigen::Vector3d& v : stone.mesh.vertices) box.extend(yaw * v);
      planning::Placement placement;
      placement.step = step;
      placement.stone_id = stone.id;
      placement.pose =
          Eigen::Translation3d(0.004 * step, -0.003 * step, base - box.min().z()) * yaw;
      placement.supported_by = below;
      std::vector<Eigen::Vector3d> contacts;
      for (const Eigen::Vector3d& v : stone.mesh.vertices) {
        const Eigen::Vector3d w = placement.pose * v;
        if (w.z() < base + 0.004) contacts.emplace_back(w.x(), w.y(), base);
      }
      placement.support = geometry::ComputeSupportPolygon(contacts, 0.002);
      placement.contact_count = static_cast<int>(contacts.size());
      placement.center_of_mass = placement.pose * stone.mass.center_of_mass;
      placement.status = planning::PlacementStatus::kAccepted;
      plan.placements.push_back(placement);
      base += box.sizes().z();
      below = stone.id;
      ++step;
    }
    planning::WritePlan(plan, out / "plan.json");
    std::cout << "wrote " << (out / "plan.json").string() << " over " << (out / "library").string()
              << "\n";
  } catch (const std::exception& error) {
    std::cerr << "render_plan_fixture: " << error.what() << "\n";
    return 1;
  }
  return 0;
}
