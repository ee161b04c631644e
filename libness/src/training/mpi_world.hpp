// SPDX-License-Identifier: MIT
// The ranks of `mpirun -np R ness train` (docs/training.md, section "Data-parallel training"):
// MPI_COMM_WORLD as a host::nn::Collective. MPI is initialised on the first call and finalised
// at exit. A process not started by an MPI launcher (no Open MPI / PMI rank variables in its
// environment) never initialises MPI.
#pragma once

#include "host/nn/collective.hpp"

namespace ness::training {

// The world of an MPI launch with more than one rank, or nullptr for a single process. Throws
// InvalidArgument when the launcher started several ranks but this build has no MPI
// (-DNESS_MPI=ON): R independent runs would overwrite each other's checkpoints.
host::nn::Collective* MpiWorld();

// Whether this build can run data-parallel over MPI.
bool HaveMpi();

}  // namespace ness::training
