#include "cli_args.h"

#include <cmath>
#include <stdexcept>

namespace pipeslam {

CliArgs::CliArgs(std::string command, const std::vector<std::string>& args,
                 const std::set<std::string>& value_options, const std::set<std::string>& flags)
    : command_(std::move(command)) {
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0) {
      positional_.push_back(a);
      continue;
    }
    std::string name = a.substr(2);
    std::optional<std::string> inline_value;
    if (const auto eq = name.find('='); eq != std::string::npos) {
      inline_value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    if (value_options.count(name)) {
      if (inline_value) {
        values_[name] = *inline_value;
      } else if (i + 1 < args.size()) {
        values_[name] = args[++i];
      } else {
        Fail("option --" + name + " needs a value");
      }
    } else if (flags.count(name) && !inline_value) {
      flags_.insert(name);
    } else {
      Fail("unknown option --" + name + " (see 'pipeslam " + command_ + " --help')");
    }
  }
}

std::optional<std::string> CliArgs::Value(const std::string& name) const {
  const auto it = values_.find(name);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string CliArgs::Value(const std::string& name, const std::string& fallback) const {
  return Value(name).value_or(fallback);
}

std::uint64_t CliArgs::UnsignedValue(const std::string& name, std::uint64_t fallback) const {
  const auto v = Value(name);
  if (!v) return fallback;
  try {
    std::size_t used = 0;
    if (!v->empty() && (*v)[0] == '-') throw std::invalid_argument("negative");
    const auto n = std::stoull(*v, &used);
    if (used != v->size()) throw std::invalid_argument("trailing");
    return n;
  } catch (const std::exception&) {
    Fail("--" + name + " must be a non-negative whole number, got '" + *v + "'");
  }
}

double CliArgs::DoubleValue(const std::string& name, double fallback) const {
  const auto v = Value(name);
  if (!v) return fallback;
  try {
    std::size_t used = 0;
    const double d = std::stod(*v, &used);
    if (used != v->size() || !std::isfinite(d)) throw std::invalid_argument("bad");
    return d;
  } catch (const std::exception&) {
    Fail("--" + name + " must be a number, got '" + *v + "'");
  }
}

void CliArgs::Fail(const std::string& what) const {
  throw UsageError("pipeslam " + command_ + ": " + what);
}

}  // namespace pipeslam
