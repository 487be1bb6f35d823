// How a session tells the outputs that follow its steps (the run log and the
// VTK series of --log and --vtk: RunOutputs, src/app/analysis_cli.h) of the
// world, without the session knowing those outputs or they the session.
#pragma once

#include <string>

namespace sculpt {

struct World;
class Stepper;

/// Told of the world on the simulation thread, at step boundaries: at the
/// start, after every step, at the end, and when T asks for a VTK frame (the
/// run log and VTK series of --log and --vtk: RunOutputs, src/app/analysis_cli.h).
class StepObserver {
 public:
  virtual ~StepObserver() = default;
  /// Before the first step; `time_step` is the step the session will take, s. Throws InputError.
  virtual void start(const World& world, const Stepper& stepper, double time_step) = 0;
  /// After each step; throws InputError when an output cannot be written (the session stops).
  virtual void after_step(const World& world, const Stepper& stepper) = 0;
  /// At the end (also after a divergence or a failed write); throws InputError when an output failed.
  virtual void finish(const World& world, const Stepper& stepper) = 0;
  /// T: a VTK frame of `world` now; returns the file it goes to. Throws InputError.
  virtual std::string vtk_frame(const World& world) = 0;
};

}  // namespace sculpt
