#pragma once
// The reference engine's design point (the paper's Table 1, reference-engine.md), which every
// start-up of re400.toml must end at.
#include <gtest/gtest.h>

#include <utility>

#include "experiments/history.hpp"

namespace lpesim::testing {

inline constexpr std::pair<const char*, double> kTable1[] = {
    {"omega_rad_s", 1500.0}, {"p_gg_Pa", 4.0e6}, {"mdot_fu_gg_kg_s", 2.760}, {"mdot_ox_gg_kg_s", 0.828},
    {"p_cc_Pa", 7.0e6}, {"mdot_fu_cc_kg_s", 34.0}, {"mdot_ox_cc_kg_s", 136.0},
    {"p_fu_pump_out_Pa", 10.8e6}, {"p_ox_pump_out_Pa", 8.7e6}, {"power_turbine_W", 1.817e6}};

// Every Table 1 variable of history row `row` within rel of its design value.
inline void expect_table1(const experiments::History& h, int row, double rel) {
  for (auto& [col, design] : kTable1) EXPECT_NEAR(h.at(row, col), design, rel * design) << col;
}

}  // namespace lpesim::testing
