// Shared pieces of the Python bindings: the progress bridge, pose conversion and the
// binding functions of each part (one file each).
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <string>

#include "bbw/error.hpp"
#include "bbw/pose.hpp"
#include "bbw/report.hpp"
#include "bbw/weights.hpp"

namespace bbw::py_bind {

namespace py = pybind11;

// Bridges an optional Python callable progress(fraction, stage) -> bool | None to a
// bbw::ProgressFn that the library may call from any thread while the GIL is released.
// The callable runs with the GIL re-acquired, at most every 50 ms (and for the first and
// last call); returning False cancels. An exception it raises, or Ctrl-C (Python's signal
// check, effective on the main thread), also cancels; rethrow() then raises it once the
// work has returned. Construct and destroy with the GIL held.
class Progress {
 public:
  explicit Progress(py::object fn) : fn_(std::move(fn)) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  ProgressFn fn() {
    return [this](double fraction, const char* stage) { return call(fraction, stage); };
  }
  bool cancelled() const { return cancelled_.load(); }
  // With the GIL held: raises the callable's exception (or KeyboardInterrupt), if any.
  void rethrow() {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  bool call(double fraction, const char* stage) {
    if (cancelled_.load()) return false;
    const auto now = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (called_ && fraction < 1.0 && now - last_ < std::chrono::milliseconds(50)) return true;
      called_ = true;
      last_ = now;
    }
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!fn_.is_none()) {
        py::object r = fn_(fraction, stage ? stage : "");
        if (!r.is_none() && !r.cast<bool>()) cancelled_ = true;
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::current_exception();
      cancelled_ = true;
    }
    return !cancelled_.load();
  }

  py::object fn_;
  std::atomic<bool> cancelled_{false};
  std::mutex mutex_;
  bool called_ = false;
  std::chrono::steady_clock::time_point last_;
  std::exception_ptr error_;
};

// Poses cross as numpy arrays of shape (#W, 4, 4) (or (#W, 3, 4)): one affine transform
// per weight function acting on rest positions, x' = A x.
Pose pose_from_array(const py::array_t<double, py::array::c_style | py::array::forcecast>& a);
py::array_t<double> pose_to_array(const Pose& pose);

// A solve's report (include/bbw/report.hpp) as the dict json.loads makes of it: the same
// keys and values as the CLI's --report.
py::object weights_report(const WeightsReportInput& in, const BbwOptions& opt,
                          const BbwResult& res);
// A bound as Python: None where it is infinite (none certified), as in the report.
py::object finite_or_none(double v);

void bind_errors(py::module_& m);
void bind_io(py::module_& m);
void bind_weights(py::module_& m);
void bind_meshing(py::module_& m);
void bind_skinning(py::module_& m);
void bind_character(py::module_& m);
void bind_rig(py::module_& m);
void bind_render(py::module_& m);

}  // namespace bbw::py_bind
