// The error types of sculpt, in one place.
//
// Every error sculpt reports is one of these, with what() a complete message
// for the user (what was wrong, where, and what was expected). The command
// line turns them into exit status 1 (src/app/cli.h). They are plain
// std::runtime_error subclasses, header-only, so any module may throw them
// without linking another: the core throws MeshError, io and render throw
// the others.
#pragma once

#include <stdexcept>

namespace sculpt {

/// Input that cannot be used: a scene, sphere, state, mesh or key-script file
/// (or a value in one) that is malformed or out of range; what() names the
/// file, the line and column or the key, and what was expected, e.g.
/// "bar.toml:12:3: block[0].counts: expected ...".
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file the user named could not be opened, read, written or renamed;
/// what() names the file and the system's reason ("cannot write 'out.png':
/// No space left on device"). A kind of InputError: the path is input, and
/// a caller that refuses bad input refuses it the same way.
class IoError : public InputError {
 public:
  using InputError::InputError;
};

/// The renderer could not start or draw; what() says why.
class RenderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// No OpenGL context could be made at all (what a test skips on).
class NoContextError : public RenderError {
 public:
  using RenderError::RenderError;
};

/// A mesh that cannot be filled with material (no triangles, no volume, an
/// impossible spacing); io reports it as an InputError naming the file.
class MeshError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sculpt
