// The MPI transport of the study (study_mpi.hpp): compiled only when LPESIM_MPI is ON, into the
// module liblpesim_mpi.so, which alone links MPI::MPI_CXX; the lpesim program loads it when a
// study asks for MPI (mpi_module.cpp), through lpesim_mpi_transport_v1 below.
#include <mpi.h>

#include "experiments/study_mpi.hpp"

namespace lpesim::experiments::mpi {

namespace {
bool g_started = false;

World mpi_init() {
  World w;
  int inited = 0;
  MPI_Initialized(&inited);
  if (!inited) {
    MPI_Init(nullptr, nullptr);
    g_started = true;
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &w.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &w.size);
  w.active = true;
  return w;
}

void mpi_finalize() {
  int done = 0;
  MPI_Finalized(&done);
  if (g_started && !done) MPI_Finalize();
  g_started = false;
}

std::vector<std::string> mpi_gather(const std::string& mine) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  // Lengths first, then the texts (an int count of chars: up to 2 GB of results per rank,
  // some 3 million engines).
  int n = static_cast<int>(mine.size());
  std::vector<int> lens(size), offs(size);
  MPI_Gather(&n, 1, MPI_INT, lens.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  std::string all;
  if (rank == 0) {
    long total = 0;
    for (int r = 0; r < size; ++r) offs[r] = static_cast<int>(total), total += lens[r];
    all.resize(static_cast<size_t>(total));
  }
  MPI_Gatherv(mine.data(), n, MPI_CHAR, rank == 0 ? all.data() : nullptr, lens.data(), offs.data(), MPI_CHAR, 0,
              MPI_COMM_WORLD);
  std::vector<std::string> out;
  if (rank == 0)
    for (int r = 0; r < size; ++r) out.push_back(all.substr(offs[r], lens[r]));
  return out;
}

int mpi_max(int v) {
  int m = v;
  MPI_Allreduce(&v, &m, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  return m;
}
}  // namespace

const Transport& mpi_transport() {
  static const Transport t{mpi_init, mpi_finalize, mpi_gather, mpi_max};
  return t;
}

}  // namespace lpesim::experiments::mpi

// The module's one entry point (mpi_module.cpp looks it up by this name).
extern "C" [[gnu::visibility("default")]] const lpesim::experiments::mpi::Transport* lpesim_mpi_transport_v1() {
  return &lpesim::experiments::mpi::mpi_transport();
}
