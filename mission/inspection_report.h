// A run's inspection report: one HTML page an operator prints to PDF from the browser (header,
// the route with its chainage, the results and their verdict, the observations with a view of
// each, the pictures), and the observations as CSV. Served by `pipeslam serve`
// (GET /api/runs/ID/report and /observations.csv); the page's images are URLs relative to the
// run's API path (files/..., snapshot?...), so it is read through the server.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace pipeslam {

struct InspectionReportInput {
  std::filesystem::path run_dir;
  nlohmann::json run = nlohmann::json::object();  // the run index's record (id, world, seed, ...)
  // The operators' annotations: [{"id", "chainage_m", "note", "created_at"}], any order.
  nlohmann::json observations = nlohmann::json::array();
};

// Both throw std::runtime_error("<file>: <what>", the file named within the run folder) when the
// folder lacks its world.yaml or report.json (a run not finished) or they cannot be read.
std::string InspectionReportHtml(const InspectionReportInput& input);
// chainage_m, x_m, y_m, z_m (the route's axis at that chainage, the world frame), the note.
std::string ObservationsCsv(const InspectionReportInput& input);

}  // namespace pipeslam
