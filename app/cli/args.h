#pragma once
// A small argument reader for the surfwrap commands: `--flag value`, `--switch`, positionals.
// Unknown flags are errors so a typo never silently changes a batch run.
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "surfwrap/core/error.h"

namespace surfwrap::cli {

/// The flags a command accepts: `values` take one value each, `switches` none.
struct Flags {
  std::set<std::string> values;
  std::set<std::string> switches;
};

class Args {
public:
  /// `valueFlags` take one value (repeatable: the last wins); `switches` take none.
  Args(const std::vector<std::string>& argv, std::set<std::string> valueFlags, std::set<std::string> switches);
  explicit Args(const std::vector<std::string>& argv, const Flags& flags) : Args(argv, flags.values, flags.switches) {}

  bool has(const std::string& flag) const { return values_.count(flag) || switchesSeen_.count(flag); }
  std::optional<std::string> get(const std::string& flag) const;
  std::string require(const std::string& flag) const;
  double getDouble(const std::string& flag, double fallback) const;
  long getInt(const std::string& flag, long fallback) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

private:
  std::map<std::string, std::string> values_;
  std::set<std::string> switchesSeen_;
  std::vector<std::string> positionals_;
};

/// True if `-h` or `--help` stands where a flag stands, read as Args reads `argv`: the word
/// after a value flag (`--out -h`) is that flag's value (a file may be named `-h`), not help.
bool asksForHelp(const std::vector<std::string>& argv, const std::set<std::string>& valueFlags);

/// A number for messages and reports: printf "%.*g" with `digits` significant digits.
std::string formatNumber(double v, int digits = 6);
/// Parses a number or throws ValueError naming the flag.
double parseDouble(const std::string& text, const std::string& what);
long parseInt(const std::string& text, const std::string& what);

}  // namespace surfwrap::cli
