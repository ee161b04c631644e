// SPDX-License-Identifier: MIT
// The exception hierarchy of ness: every error the library throws derives from ness::Error.
// The library never calls exit() or abort(); the CLI catches ness::Error and returns 1.
#pragma once

#include <stdexcept>
#include <string>

namespace ness {

// Root of every exception thrown by ness.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An argument or options struct violated a documented precondition.
class InvalidArgument : public Error {
 public:
  using Error::Error;
};

// A file could not be read or written, or its content is malformed. The message names the file.
class IoError : public Error {
 public:
  using Error::Error;
};

// An exchange between the ranks of a data-parallel training run (MPI) failed or was malformed.
class CollectiveError : public Error {
 public:
  using Error::Error;
};

// An OpenCL call failed. status() is the OpenCL error code, call() the API function name.
class DeviceError : public Error {
 public:
  DeviceError(const std::string& message, int status, std::string call)
      : Error(message), status_(status), call_(std::move(call)) {}
  int status() const { return status_; }
  const std::string& call() const { return call_; }

 private:
  int status_;
  std::string call_;
};

// A kernel program failed to build. Carries the kernel file, the build options and the full log.
class BuildError : public DeviceError {
 public:
  BuildError(const std::string& message,
             int status,
             std::string kernel_file,
             std::string options,
             std::string build_log)
      : DeviceError(message, status, "clBuildProgram"),
        kernel_file_(std::move(kernel_file)),
        options_(std::move(options)),
        build_log_(std::move(build_log)) {}
  const std::string& kernel_file() const { return kernel_file_; }
  const std::string& options() const { return options_; }
  const std::string& build_log() const { return build_log_; }

 private:
  std::string kernel_file_;
  std::string options_;
  std::string build_log_;
};

}  // namespace ness
