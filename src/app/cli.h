// The command line of the sculpt executable.
#pragma once

namespace sculpt {

/// Parses the command line and runs the chosen command; returns the exit
/// status:
///   0  success;
///   1  bad input (a scene, mesh, sphere, state or key-script file, or a
///      value in one; an unwritable output) or a failed run (diverged,
///      render failure);
///   2  bad command line (an unknown option, a value out of range, options
///      that do not go together, a file argument that does not exist);
///   3  a window session whose window could not be opened (no display);
///      `--headless` runs the same session without one.
int run_cli(int argc, char** argv);

}  // namespace sculpt
