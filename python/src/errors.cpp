// The library's exceptions as Python classes, same messages:
//   bbw.Error (RuntimeError)           the base of everything below
//   bbw.ParseError (Error, ValueError) a file could not be read; .file, .line, .reason
//   bbw.InvalidInput (Error, ValueError) input that parsed but is invalid
//   bbw.Cancelled (Error)              long work stopped by its progress callback
//   bbw.ResourceLimit (Error, MemoryError) the work would need more memory than allowed
#include "bbw/error.hpp"
#include "common.hpp"

namespace bbw::py_bind {

namespace {

// Module-lifetime class objects (the interpreter keeps the module, hence them, alive).
struct ErrorClasses {
  py::object error, parse, invalid, cancelled, resource;
};
ErrorClasses& classes() {
  static ErrorClasses* c = new ErrorClasses();  // never destroyed: outlives the interpreter
  return *c;
}

py::object new_class(py::module_& m, const char* name, py::handle bases, const char* doc) {
  const std::string full = std::string("bbw.") + name;
  PyObject* cls = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases.ptr(), nullptr);
  if (!cls) throw py::error_already_set();
  py::object o = py::reinterpret_steal<py::object>(cls);
  m.attr(name) = o;
  return o;
}

}  // namespace

void bind_errors(py::module_& m) {
  ErrorClasses& c = classes();
  c.error =
      new_class(m, "Error", PyExc_RuntimeError, "Base of every error bbw raises on bad input.");
  c.parse = new_class(m, "ParseError", py::make_tuple(c.error, py::handle(PyExc_ValueError)),
                      "A file could not be read or parsed: str(e) is 'FILE:LINE: reason'; "
                      "e.file, e.line (0 when it does not apply) and e.reason.");
  c.invalid = new_class(m, "InvalidInput", py::make_tuple(c.error, py::handle(PyExc_ValueError)),
                        "Input that parsed but is invalid; the message names the element or "
                        "handle.");
  c.cancelled = new_class(m, "Cancelled", py::make_tuple(c.error),
                          "Long work stopped because its progress callback returned False.");
  c.resource = new_class(m, "ResourceLimit", py::make_tuple(c.error, py::handle(PyExc_MemoryError)),
                         "The work would need more memory than allowed (max_memory).");
  py::register_exception_translator([](std::exception_ptr p) {
    if (!p) return;
    ErrorClasses& k = classes();
    try {
      std::rethrow_exception(p);
    } catch (const ParseError& e) {
      py::object inst = k.parse(e.what());
      inst.attr("file") = e.file();
      inst.attr("line") = e.line();
      inst.attr("reason") = e.reason();
      PyErr_SetObject(k.parse.ptr(), inst.ptr());
    } catch (const InvalidInput& e) {
      PyErr_SetString(k.invalid.ptr(), e.what());
    } catch (const Cancelled& e) {
      PyErr_SetString(k.cancelled.ptr(), e.what());
    } catch (const ResourceLimit& e) {
      PyErr_SetString(k.resource.ptr(), e.what());
    } catch (const Error& e) {
      PyErr_SetString(k.error.ptr(), e.what());
    }
  });
}

}  // namespace bbw::py_bind
