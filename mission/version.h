#pragma once

namespace pipeslam {
inline constexpr const char* kPipeslamVersion = "0.1.0";
}  // namespace pipeslam
