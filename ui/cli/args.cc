#include "args.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace facesculpt::cli {

Result<Args> Args::parse(const Command& cmd, int argc, char** argv, int first) {
  Args a;
  a.cmd_ = &cmd;
  for (int i = first; i < argc; ++i) {
    std::string s = argv[i];
    if (s == "--help" || s == "-h") {
      a.help_ = true;
      continue;
    }
    if (s.rfind("--", 0) != 0) {
      a.positional_.push_back(s);
      continue;
    }
    std::string name = s.substr(2), value;
    if (auto eq = name.find('='); eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
    }
    const OptionSpec* spec = nullptr;
    for (const auto& o : cmd.options)
      if (o.name == name) spec = &o;
    if (!spec) return fail("facesculpt " + cmd.name + ": unknown option --" + name + " (see --help)");
    if (!spec->value_name.empty() && value.empty()) {
      if (i + 1 >= argc) return fail("facesculpt " + cmd.name + ": option --" + name + " needs a value");
      value = argv[++i];
    }
    a.values_[name] = value;
  }
  return a;
}

std::string Args::get(const std::string& name) const {
  auto it = values_.find(name);
  if (it != values_.end()) return it->second;
  for (const auto& o : cmd_->options)
    if (o.name == name) return o.default_value;
  return "";
}

Result<long> Args::get_int(const std::string& name, long lo, long hi) const {
  std::string s = get(name);
  errno = 0;
  char* end = nullptr;
  long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || *end != '\0' || errno == ERANGE)
    return fail("facesculpt " + cmd_->name + ": --" + name + " must be an integer (got '" + s + "')");
  if (v < lo || v > hi)
    return fail("facesculpt " + cmd_->name + ": --" + name + " must be between " + std::to_string(lo) + " and " +
                std::to_string(hi) + " (got " + s + ")");
  return v;
}

Result<double> Args::get_double(const std::string& name, double lo, double hi) const {
  std::string s = get(name);
  errno = 0;
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    return fail("facesculpt " + cmd_->name + ": --" + name + " must be a number (got '" + s + "')");
  if (v < lo || v > hi)
    return fail("facesculpt " + cmd_->name + ": --" + name + " must be between " + std::to_string(lo) + " and " +
                std::to_string(hi) + " (got " + s + ")");
  return v;
}

std::string help_text(const Command& cmd) {
  std::ostringstream o;
  o << "usage: facesculpt " << cmd.name << " " << cmd.usage << "\n\n" << cmd.summary << "\n\noptions:\n";
  for (const auto& op : cmd.options) {
    std::string left = "  --" + op.name + (op.value_name.empty() ? "" : " " + op.value_name);
    o << left;
    o << std::string(left.size() < 26 ? 26 - left.size() : 1, ' ') << op.help;
    if (!op.default_value.empty()) o << " (default: " << op.default_value << ")";
    o << "\n";
  }
  o << "  --help                  show this help\n";
  return o.str();
}

}  // namespace facesculpt::cli
