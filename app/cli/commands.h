#pragma once
// The surfwrap commands (shared/DESIGN.md "Command-line contract"). Each takes the
// arguments after the command name and returns the process exit code; errors are thrown
// as surfwrap::Error and turned into one line on stderr by main().
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "args.h"

namespace surfwrap::cli {

using Argv = std::vector<std::string>;

// Results go to `out` (stdout), warnings to `err` (stderr) so scripts can tell them apart.
int cmdInfo(const Argv& args, std::ostream& out, std::ostream& err);    // cmd_info.cpp
int cmdSynth(const Argv& args, std::ostream& out, std::ostream& err);   // cmd_synth.cpp
int cmdBasis(const Argv& args, std::ostream& out, std::ostream& err);   // cmd_basis.cpp
int cmdWrap(const Argv& args, std::ostream& out, std::ostream& err);    // cmd_wrap.cpp
int cmdDrape(const Argv& args, std::ostream& out, std::ostream& err);   // cmd_drape.cpp
int cmdInfill(const Argv& args, std::ostream& out, std::ostream& err);  // cmd_infill.cpp
int cmdEval(const Argv& args, std::ostream& out, std::ostream& err);    // cmd_eval.cpp

// The flags each command parses (defined next to it), so help detection reads its
// arguments exactly as the command will.
Flags infoFlags();
Flags synthFlags();
Flags basisFlags();
Flags wrapFlags();
Flags drapeFlags();
Flags infillFlags();
Flags evalFlags();

struct Command {
  const char* name;
  const char* usage;  ///< the synopsis `surfwrap --help` lists (the contract's lines, no elisions)
  const char* help;   ///< the full usage `surfwrap NAME --help` prints: every flag, one per line
  int (*run)(const Argv&, std::ostream&, std::ostream&);
  Flags (*flags)();   ///< what `run` parses; the word after a value flag is never a help request
};
const std::vector<Command>& commands();

/// Runs `surfwrap ARGS...` in-process (used by main and by tests). Prints errors as one
/// line "surfwrap: error: ..." on `err` and returns non-zero.
int runCli(const Argv& args, std::ostream& out, std::ostream& err);

}  // namespace surfwrap::cli
