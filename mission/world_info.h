// A world's summary as `pipeslam worlds` and the run manifest report it.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "world/world.h"

namespace pipeslam {

nlohmann::json WorldSummaryJson(const World& world);
std::string ReadWorldText(const World& world);

}  // namespace pipeslam
