// Command-line options for the facesculpt subcommands: declared with their help text, parsed
// with one-line errors naming the offending option.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "result.h"

namespace facesculpt::cli {

struct OptionSpec {
  std::string name;        // without the leading "--"
  std::string value_name;  // empty for a flag
  std::string help;
  std::string default_value;
};

struct Command {
  std::string name;
  std::string summary;
  std::string usage;
  std::vector<OptionSpec> options;
};

class Args {
 public:
  // Parses argv[first..]; "--help" anywhere sets help().
  static Result<Args> parse(const Command& cmd, int argc, char** argv, int first);
  bool help() const { return help_; }
  bool flag(const std::string& name) const { return values_.count(name) > 0; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name) const;  // value or the declared default
  Result<long> get_int(const std::string& name, long lo, long hi) const;
  Result<double> get_double(const std::string& name, double lo, double hi) const;  // finite, in [lo, hi]
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  const Command* cmd_ = nullptr;
  bool help_ = false;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

std::string help_text(const Command& cmd);

}  // namespace facesculpt::cli
