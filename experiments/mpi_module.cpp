// The lpesim program's MPI transport (study_mpi.hpp): liblpesim_mpi.so, loaded at the first
// call. Linked into the program, MPI's libraries (libmpi, Open RTE and PAL, hwloc, libevent)
// were loaded by every lpesim process, some 3 ms and 4 million instructions before main, for
// the few that run under mpirun. The module lies beside the program (the build tree) or in
// lib/lpesim of an installed tree (LPESIM_MPI_MODULE_RELDIR: from bin/ to there).
#include <dlfcn.h>

#include <filesystem>
#include <string>
#include <system_error>

#include "experiments/study_mpi.hpp"

namespace lpesim::experiments::mpi {

namespace {

const Transport* g_loaded = nullptr;
std::string g_error;

std::string program_dir() {  // as lpesim_main.cpp finds the program for the study's processes
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

std::string load() {
  if (g_loaded) return "";
  if (!g_error.empty()) return g_error;
  const std::string dir = program_dir();
  std::string why;
  for (const std::string& path : {dir + "/liblpesim_mpi.so", dir + "/" LPESIM_MPI_MODULE_RELDIR "/liblpesim_mpi.so"}) {
    // RTLD_GLOBAL: Open MPI's own components, which it loads in turn, resolve symbols of libmpi.
    void* h = dlopen(path.c_str(), RTLD_NOW | RTLD_GLOBAL);
    if (!h) {
      why += std::string(why.empty() ? "" : "; ") + dlerror();
      continue;
    }
    using Entry = const Transport* (*)();
    auto entry = reinterpret_cast<Entry>(dlsym(h, "lpesim_mpi_transport_v1"));
    if (!entry) {
      why += std::string(why.empty() ? "" : "; ") + path + ": no lpesim_mpi_transport_v1";
      continue;
    }
    g_loaded = entry();
    return "";
  }
  g_error = "this lpesim was built with MPI, but its MPI transport cannot be loaded (" + why + ")";
  return g_error;
}

const Transport& loaded() {
  load();
  return *g_loaded;  // the study asked load_error() first
}

World module_init() {
  if (!load().empty()) return World{};
  return loaded().init();
}
void module_finalize() {
  if (g_loaded) g_loaded->finalize();
}
std::vector<std::string> module_gather(const std::string& mine) { return loaded().gather(mine); }
int module_max(int v) { return loaded().max_over_ranks(v); }

}  // namespace

const Transport& module_transport() {
  static const Transport t{module_init, module_finalize, module_gather, module_max, load};
  return t;
}

}  // namespace lpesim::experiments::mpi
