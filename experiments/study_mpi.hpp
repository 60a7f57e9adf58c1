#pragma once
// The study's one door to MPI. The library (study_mpi.cpp) knows no MPI: it calls a Transport
// that the lpesim program installs when it was built with MPI (CMake option LPESIM_MPI:
// study_mpi_transport.cpp, the only file that includes <mpi.h>, in the target
// lpesim_study_mpi, the only one linked to MPI::MPI_CXX). So lpesim::experiments and its
// installed package need no MPI, and without a transport every call is the one-process answer
// and built_with_mpi() says so.
#include <string>
#include <vector>

namespace lpesim::experiments::mpi {

struct World {
  int rank = 0, size = 1;
  bool active = false;  // MPI was initialised (by init())
};

struct Transport {
  World (*init)();
  void (*finalize)();
  std::vector<std::string> (*gather)(const std::string& mine);
  int (*max_over_ranks)(int v);
  // Where the transport is loaded on demand (mpi_module.cpp): "" once it is loaded, else why
  // it cannot be. nullptr: always ready.
  std::string (*load)() = nullptr;
};
void install(const Transport& t);   // lpesim_main.cpp, once, before any study
// Defined in study_mpi_transport.cpp (LPESIM_MPI builds only), the module liblpesim_mpi.so,
// which exports it to the program as lpesim_mpi_transport_v1 (mpi_module.cpp loads it).
const Transport& mpi_transport();
// The program's transport: loads liblpesim_mpi.so at the first use (mpi_module.cpp), so that
// only a study under MPI pays for loading MPI (some 3 ms and 4 million instructions a process).
const Transport& module_transport();

bool built_with_mpi();  // a transport is installed
// "" when the installed transport can be used (loading it if it is loaded on demand), else why not.
std::string load_error();
// The environment of a process started by mpirun / mpiexec (OpenMPI's OMPI_COMM_WORLD_SIZE,
// MPICH's PMI_SIZE; a PMIx launch counts 1 until MPI says); 0 when there is none.
int launched_size();

// MPI_Init (once) and the world's rank and size. Without a transport: rank 0 of 1.
World init();
void finalize();  // MPI_Finalize if init() started MPI
// Every rank's text, in rank order, on rank 0 (the others get an empty vector).
std::vector<std::string> gather(const std::string& mine);
// The largest of every rank's value, on every rank.
int max_over_ranks(int v);

}  // namespace lpesim::experiments::mpi
