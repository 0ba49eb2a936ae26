#include <exception>
#include <ostream>

#include "commands.h"
#include "surfwrap/core/error.h"

namespace surfwrap::cli {

const std::vector<Command>& commands() {
  static const std::vector<Command> list{
      {"info", "info VOLUME", cmdInfo},
      {"synth", "synth NAME --out VOLUME [--truth MASK] [--size N] [--seed S] [--noise X]", cmdSynth},
      {"basis", "basis --paint MASK --cell-size N --out MESH", cmdBasis},
      {"wrap", "wrap --target VOLUME --range LO:HI [--range2 LO:HI] (--paint MASK [--cell-size N] | --basis MESH) ... --out MESH",
       cmdWrap},
      {"drape", "drape --target VOLUME --range LO:HI --surface ZGRID|MESH [--shift DZ] [--raise] ... --out MESH|ZGRID", cmdDrape},
      {"infill", "infill --points PICKS --axis inline|crossline --target VOLUME --out ZGRID", cmdInfill},
      {"eval", "eval --labels A --truth B [--report REPORT.json]", cmdEval},
  };
  return list;
}

static void usage(std::ostream& os) {
  os << "usage: surfwrap COMMAND [OPTIONS]\n\ncommands:\n";
  for (const auto& c : commands()) os << "  surfwrap " << c.usage << "\n";
}

int runCli(const Argv& args, std::ostream& out, std::ostream& err) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    usage(args.empty() ? err : out);
    return args.empty() ? 2 : 0;
  }
  for (const auto& c : commands()) {
    if (args[0] != c.name) continue;
    try {
      return c.run(Argv(args.begin() + 1, args.end()), out);
    } catch (const CancelledError& e) {
      err << "surfwrap: " << e.what() << "\n";
      return 130;
    } catch (const Error& e) {
      err << "surfwrap: error: " << e.what() << "\n";
      return 1;
    } catch (const std::bad_alloc&) {
      err << "surfwrap: error: out of memory\n";
      return 1;
    } catch (const std::exception& e) {
      err << "surfwrap: internal error: " << e.what() << "\n";
      return 3;
    }
  }
  err << "surfwrap: error: unknown command '" << args[0] << "'\n";
  usage(err);
  return 2;
}

}  // namespace surfwrap::cli
