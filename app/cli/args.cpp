#include "args.h"

#include <cmath>

namespace surfwrap::cli {

namespace {
// `--name` or `--name=value`; anything else (including `-h` and `-`) is a positional.
bool isLongFlag(const std::string& a) { return a.size() > 2 && a.rfind("--", 0) == 0; }
}  // namespace

Args::Args(const std::vector<std::string>& argv, std::set<std::string> valueFlags, std::set<std::string> switches) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (isLongFlag(a)) {
      std::string flag = a, value;
      bool inlineValue = false;
      if (auto eq = a.find('='); eq != std::string::npos) {
        flag = a.substr(0, eq);
        value = a.substr(eq + 1);
        inlineValue = true;
      }
      if (valueFlags.count(flag)) {
        if (!inlineValue) {
          if (i + 1 >= argv.size()) throw ValueError(flag + " needs a value");
          value = argv[++i];
        }
        values_[flag] = value;
      } else if (switches.count(flag) && !inlineValue) {
        switchesSeen_.insert(flag);
      } else {
        throw ValueError("unknown option " + flag);
      }
    } else {
      positionals_.push_back(a);
    }
  }
}

bool asksForHelp(const std::vector<std::string>& argv, const std::set<std::string>& valueFlags) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") return true;
    // The same rule as the constructor's: a value flag without `=` takes the next word.
    if (isLongFlag(a) && a.find('=') == std::string::npos && valueFlags.count(a)) ++i;
  }
  return false;
}

std::optional<std::string> Args::get(const std::string& flag) const {
  auto it = values_.find(flag);
  if (it == values_.end()) return std::nullopt;
  return it->second;
}

std::string Args::require(const std::string& flag) const {
  auto v = get(flag);
  if (!v) throw ValueError("missing required option " + flag);
  return *v;
}

double Args::getDouble(const std::string& flag, double fallback) const {
  auto v = get(flag);
  return v ? parseDouble(*v, flag) : fallback;
}

long Args::getInt(const std::string& flag, long fallback) const {
  auto v = get(flag);
  return v ? parseInt(*v, flag) : fallback;
}

std::string formatNumber(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

double parseDouble(const std::string& text, const std::string& what) {
  try {
    std::size_t used = 0;
    const double d = std::stod(text, &used);
    if (used == text.size() && std::isfinite(d)) return d;
  } catch (const std::logic_error&) {
  }
  throw ValueError(what + " expects a number, got '" + text + "'");
}

long parseInt(const std::string& text, const std::string& what) {
  try {
    std::size_t used = 0;
    const long n = std::stol(text, &used);
    if (used == text.size()) return n;
  } catch (const std::logic_error&) {
  }
  throw ValueError(what + " expects a whole number, got '" + text + "'");
}

}  // namespace surfwrap::cli
