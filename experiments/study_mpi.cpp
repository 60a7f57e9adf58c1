#include "experiments/study_mpi.hpp"

#include <algorithm>
#include <cstdlib>

namespace lpesim::experiments::mpi {

namespace {
const Transport* g_transport = nullptr;
bool g_active = false;
}  // namespace

void install(const Transport& t) { g_transport = &t; }
bool built_with_mpi() { return g_transport != nullptr; }
std::string load_error() { return g_transport && g_transport->load ? g_transport->load() : std::string(); }

int launched_size() {
  for (const char* k : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* v = std::getenv(k)) return std::max(1, std::atoi(v));
  if (std::getenv("PMIX_RANK")) return 1;
  return 0;
}

World init() {
  if (!g_transport) return World{};
  World w = g_transport->init();
  g_active = w.active;
  return w;
}
void finalize() {
  if (g_transport && g_active) g_transport->finalize();
  g_active = false;
}
std::vector<std::string> gather(const std::string& mine) {
  return g_transport && g_active ? g_transport->gather(mine) : std::vector<std::string>{mine};
}
int max_over_ranks(int v) { return g_transport && g_active ? g_transport->max_over_ranks(v) : v; }

}  // namespace lpesim::experiments::mpi
