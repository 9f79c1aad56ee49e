// The estimator's noise model derived from the world's sensor settings (the noise preset and
// the world's overrides), so that the simulator and the estimator describe the same sensors.
#pragma once

#include "estimation/cooperative_estimator.h"
#include "world/world.h"

namespace pipeslam {

EstimatorSettings EstimatorSettingsFor(const World& world);

}  // namespace pipeslam
