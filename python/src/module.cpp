// SPDX-License-Identifier: MIT
// The extension module ness._ness (docs/python.md); the package ness/ re-exports it.
#include "ness/version.hpp"

#include "python/src/bindings.hpp"

NB_MODULE(_ness, m) {
  m.doc() = "NeSS-ST keypoints on OpenCL: bindings of libness (docs/python.md).";
  m.attr("__version__") = NESS_VERSION;
  ness::python::BindErrors(m);
  ness::python::BindDevices(m);
  ness::python::BindDetector(m);
  ness::python::BindDescriptors(m);
  ness::python::BindStability(m);
  ness::python::BindNessModel(m);
}
