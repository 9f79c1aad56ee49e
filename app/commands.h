// The `pipeslam` subcommands. Each returns the process exit code; user errors are thrown as
// std::runtime_error with a message that names the input and the problem.
#pragma once

#include <string>
#include <vector>

namespace pipeslam {

int WorldsCommand(const std::vector<std::string>& args);
int SimulateCommand(const std::vector<std::string>& args);
int ReplayCommand(const std::vector<std::string>& args);
int BenchCommand(const std::vector<std::string>& args);
int EvalCommand(const std::vector<std::string>& args);
int RunCommand(const std::vector<std::string>& args);
int SnapshotCommand(const std::vector<std::string>& args);
int RenderCommand(const std::vector<std::string>& args);
int ServeCommand(const std::vector<std::string>& args);
int ImportCommand(const std::vector<std::string>& args);

}  // namespace pipeslam
