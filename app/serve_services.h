// The services `pipeslam serve` gives the web server: worlds (built in, and CAD models uploaded
// into worlds_dir), planning, runs computed by the same code as `pipeslam run`, snapshots.
#pragma once

#include <filesystem>

#include "server.h"

namespace pipeslam {

ServerServices MakeServerServices(const std::filesystem::path& worlds_dir);

}  // namespace pipeslam
