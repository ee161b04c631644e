// SPDX-License-Identifier: MIT
// ness::Error -> Python exceptions (docs/python.md, section "Errors"), the message kept:
// InvalidArgument -> ValueError, IoError -> OSError, DeviceError -> ness.DeviceError (a
// RuntimeError with .status and .call), BuildError -> ness.BuildError (a DeviceError with
// .kernel_file, .options and .build_log), any other ness::Error -> RuntimeError.
#include <nanobind/stl/string.h>

#include "ness/error.hpp"

#include "python/src/bindings.hpp"

namespace ness::python {

namespace nb = nanobind;

namespace {

PyObject* g_device_error = nullptr;
PyObject* g_build_error = nullptr;

void Raise(PyObject* type, const DeviceError& e, const BuildError* build) {
  nb::object instance = nb::borrow(type)(e.what());
  instance.attr("status") = e.status();
  instance.attr("call") = e.call();
  if (build != nullptr) {
    instance.attr("kernel_file") = build->kernel_file();
    instance.attr("options") = build->options();
    instance.attr("build_log") = build->build_log();
  }
  PyErr_SetObject(type, instance.ptr());
}

}  // namespace

void BindErrors(nb::module_& m) {
  g_device_error = PyErr_NewExceptionWithDoc(
      "ness.DeviceError",
      "An OpenCL call failed (ness::DeviceError): .status is the OpenCL error code, .call the API "
      "function.",
      PyExc_RuntimeError,
      nullptr);
  g_build_error = PyErr_NewExceptionWithDoc(
      "ness.BuildError",
      "A kernel program failed to build (ness::BuildError): .kernel_file, .options, .build_log.",
      g_device_error,
      nullptr);
  m.attr("DeviceError") = nb::handle(g_device_error);
  m.attr("BuildError") = nb::handle(g_build_error);
  nb::register_exception_translator([](const std::exception_ptr& p, void*) {
    try {
      std::rethrow_exception(p);
    } catch (const BuildError& e) {
      Raise(g_build_error, e, &e);
    } catch (const DeviceError& e) {
      Raise(g_device_error, e, nullptr);
    } catch (const InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const IoError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
}

}  // namespace ness::python
