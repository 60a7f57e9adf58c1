// Downstream use of the installed lpesim package: load an engine file, build its model, and run
// a short nested start-up through the experiments' run entry point (what `lpesim run` does).
//   downstream ENGINE_FILE OUT_DIR [T_END_S]
// Prints the model's size and run_command's line; exits with run_command's code.
#include <cstdlib>
#include <iostream>

#include "experiments/run.hpp"
#include "model/engine_loader.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: downstream ENGINE_FILE OUT_DIR [T_END_S]\n";
    return 2;
  }
  try {
    const auto model = lpesim::model::load_engine(argv[1]);
    std::cout << "downstream: model of " << argv[1] << ": " << model->n_unknowns() << " unknowns, "
              << model->n_states() << " states\n";
  } catch (const std::exception& e) {
    std::cerr << "downstream: " << e.what() << "\n";
    return 2;
  }
  lpesim::experiments::RunRequest req;
  req.engine_file = argv[1];
  req.solver = "nested";
  req.out_dir = argv[2];
  req.t_end_s = argc > 3 ? std::atof(argv[3]) : 0.05;
  req.progress = false;
  return lpesim::experiments::run_command(req, std::cout, std::cerr);
}
