#pragma once

#include <string>

#include "engine/planning/plan.h"
#include "engine/stones/stone_library.h"
#include "ui/render/scene.h"

namespace cairn::render {

/// Which plan overlays to draw.
struct PlanOverlays {
  bool support = false;   ///< support polygons: outline and translucent fill
  bool com = false;       ///< centres of mass, dropped onto their support plane
  bool contacts = false;  ///< contact points (the support outline's) with the support normal
  bool labels = false;    ///< step number and stone id over each stone
};

/// Parses a comma-separated list of "support", "com", "contacts", "labels",
/// or "all" or "none".
/// @throws cairn::InputError naming the unknown item.
PlanOverlays ParsePlanOverlays(const std::string& list);

/// The scene of a plan: every placement's stone mesh (from `library`, looked
/// up by id) at the placement's pose, in the stone's colour, with the chosen
/// overlays. A CoM whose vertical projection falls inside its support polygon
/// gets a green foot, outside a red one.
/// @throws cairn::InputError when a placement's stone is not in `library`
///   or has no mesh (refused).
Scene MakePlanScene(const planning::Plan& plan, const stones::StoneLibrary& library,
                    const PlanOverlays& overlays);

}  // namespace cairn::render
