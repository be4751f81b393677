// The `bbw` Python module (bbw._bbw; python/bbw/__init__.py re-exports it): a thin layer over
// the library. Arrays are numpy: inputs are converted once to the library's column-major
// Eigen matrices, outputs are returned without a copy (numpy arrays owning the result).
// Keyword defaults are read from default-constructed option structs when the module is
// imported, so they are the library's. Errors are the library's exceptions, mapped to
// Python classes with the same messages. Long work releases the GIL; a progress callback
// (re-acquiring it) can cancel.
#include "common.hpp"

namespace py = pybind11;

PYBIND11_MODULE(_bbw, m) {
  m.doc() = "Bounded biharmonic weights (Jacobson et al. 2011): the bbw library from Python";
  bbw::py_bind::bind_errors(m);
  bbw::py_bind::bind_io(m);
  bbw::py_bind::bind_weights(m);
  bbw::py_bind::bind_meshing(m);
  bbw::py_bind::bind_skinning(m);
  bbw::py_bind::bind_character(m);
  bbw::py_bind::bind_rig(m);
  bbw::py_bind::bind_render(m);
}
