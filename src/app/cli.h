// The command line of the sculpt executable.
#pragma once

namespace sculpt {

/// Parses the command line and runs the chosen command; returns the exit
/// status (0 success, 1 bad input or a failed run, 2 bad command line).
int run_cli(int argc, char** argv);

}  // namespace sculpt
