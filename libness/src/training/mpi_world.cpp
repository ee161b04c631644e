// SPDX-License-Identifier: MIT
// MpiWorld (see mpi_world.hpp): the launcher's rank count from the environment, and with
// NESS_HAVE_MPI an all-gather on MPI_COMM_WORLD (sizes first, then MPI_Allgatherv).
#include "libness/src/training/mpi_world.hpp"

#include <climits>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "ness/error.hpp"

#ifdef NESS_HAVE_MPI
// The C API only: without these, Open MPI's mpi.h pulls in its deprecated C++ bindings.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace ness::training {
namespace {

// The world size an MPI launcher announced in the environment (1 when none did).
int LauncherWorldSize() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE", "MPI_LOCALNRANKS"}) {
    if (const char* v = std::getenv(name); v != nullptr && *v != '\0') {
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (end != v && *end == '\0' && n >= 1 && n <= INT_MAX) return static_cast<int>(n);
    }
  }
  return 1;
}

#ifdef NESS_HAVE_MPI
void Check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, text, &len);
  throw CollectiveError(std::string("MPI: ") + what + " failed: " + std::string(text, len));
}

class MpiCollective : public host::nn::Collective {
 public:
  MpiCollective() {
    int initialised = 0;
    MPI_Initialized(&initialised);
    if (!initialised) {
      Check(MPI_Init(nullptr, nullptr), "MPI_Init");
      std::atexit([] {
        int finalised = 0;
        MPI_Finalized(&finalised);
        if (!finalised) MPI_Finalize();
      });
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    Check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
    Check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }

  std::vector<std::vector<unsigned char>> AllGather(const void* data, size_t bytes) override {
    if (bytes > size_t(INT_MAX))
      throw CollectiveError("MPI: one exchange of " + std::to_string(bytes) +
                            " bytes is too large");
    const uint64_t mine = bytes;
    std::vector<uint64_t> sizes(size_);
    Check(MPI_Allgather(&mine, 1, MPI_UINT64_T, sizes.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD),
          "MPI_Allgather");
    std::vector<int> counts(size_), displs(size_);
    uint64_t total = 0;
    for (int r = 0; r < size_; ++r) {
      if (sizes[r] > uint64_t(INT_MAX) || total + sizes[r] > uint64_t(INT_MAX))
        throw CollectiveError("MPI: the ranks' exchange exceeds 2 GiB");
      counts[r] = static_cast<int>(sizes[r]);
      displs[r] = static_cast<int>(total);
      total += sizes[r];
    }
    std::vector<unsigned char> all(total);
    Check(MPI_Allgatherv(data,
                         static_cast<int>(bytes),
                         MPI_BYTE,
                         all.data(),
                         counts.data(),
                         displs.data(),
                         MPI_BYTE,
                         MPI_COMM_WORLD),
          "MPI_Allgatherv");
    bytes_sent += bytes;
    bytes_received += total - bytes;
    std::vector<std::vector<unsigned char>> out(size_);
    for (int r = 0; r < size_; ++r)
      out[r].assign(all.begin() + displs[r], all.begin() + displs[r] + counts[r]);
    return out;
  }

  [[noreturn]] void Abort(int exit_code) override {
    MPI_Abort(MPI_COMM_WORLD, exit_code);
    std::_Exit(exit_code);
  }

 private:
  int rank_ = 0, size_ = 1;
};
#endif

}  // namespace

bool HaveMpi() {
#ifdef NESS_HAVE_MPI
  return true;
#else
  return false;
#endif
}

host::nn::Collective* MpiWorld() {
  const int launched = LauncherWorldSize();
  if (launched <= 1) return nullptr;
#ifdef NESS_HAVE_MPI
  static std::unique_ptr<MpiCollective> world = std::make_unique<MpiCollective>();
  return world->size() > 1 ? world.get() : nullptr;
#else
  throw InvalidArgument("started as one of " + std::to_string(launched) +
                        " MPI ranks, but this ness was built without MPI: rebuild with "
                        "libopenmpi-dev installed (-DNESS_MPI=ON) for data-parallel training");
#endif
}

}  // namespace ness::training
