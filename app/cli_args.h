// A small command-line parser: "--name value", "--flag", positional arguments. Unknown or
// malformed options raise UsageError("<command>: <what is wrong>") (a std::runtime_error).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace pipeslam {

// A command used wrongly (an unknown option, a bad value): `pipeslam` exits 2 for it.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class CliArgs {
 public:
  CliArgs(std::string command, const std::vector<std::string>& args,
          const std::set<std::string>& value_options, const std::set<std::string>& flags);

  bool Flag(const std::string& name) const { return flags_.count(name) > 0; }
  std::optional<std::string> Value(const std::string& name) const;
  std::string Value(const std::string& name, const std::string& fallback) const;
  std::uint64_t UnsignedValue(const std::string& name, std::uint64_t fallback) const;
  double DoubleValue(const std::string& name, double fallback) const;
  const std::vector<std::string>& Positional() const { return positional_; }
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  std::string command_;
  std::map<std::string, std::string> values_;
  std::set<std::string> flags_;
  std::vector<std::string> positional_;
};

}  // namespace pipeslam
