// The physics engines behind RigidWorld, by name.
#include <memory>
#include <string>

#include "engine/core/error.h"
#include "engine/physics/mujoco_world.h"
#include "engine/physics/world.h"

namespace cairn::physics {

const char* EngineName(Engine engine) {
  switch (engine) {
    case Engine::kBullet:
      return "bullet";
    case Engine::kMujoco:
      return "mujoco";
  }
  return "?";
}

Engine ParseEngine(const std::string& name) {
  if (name == "bullet") return Engine::kBullet;
  if (name == "mujoco") return Engine::kMujoco;
  throw InputError("unknown physics engine '" + name + "' (bullet or mujoco)");
}

std::unique_ptr<RigidWorld> MakeWorld(Engine engine, const WorldOptions& options) {
  switch (engine) {
    case Engine::kBullet:
      return std::make_unique<World>(options);
    case Engine::kMujoco:
      return std::make_unique<MujocoWorld>(options);
  }
  throw InputError(std::string("physics engine '") + EngineName(engine) + "' is not built");
}

}  // namespace cairn::physics
