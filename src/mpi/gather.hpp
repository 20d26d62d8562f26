// Output and checks of a decomposed run: every rank's particles in one set.
#pragma once

#include <mpi.h>

#include "mps/particles.hpp"

namespace mps {

// Collective. On root: the particles of all ranks, sorted by id; elsewhere: empty.
ParticleSet gather_particles(MPI_Comm comm, const ParticleSet& local, int root = 0);

}  // namespace mps
