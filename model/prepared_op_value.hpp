#pragma once
// What each kind of prepared op assigns (EngineModel::op_value), in a header: prepared_ops.cpp
// runs ops through it one record at a time, and the compiled sequences (compiled_sequences.hpp,
// generated at build time) call the same function with the record's indices as constants, so
// both compute the same floating-point operations on the same operands.
#include <algorithm>
#include <cmath>

#include "model/engine_model.hpp"
#include "model/plain_x.hpp"

namespace lpesim::model {

// The kinds that assign an unknown, for dispatch by kind (op_value, residual_of below).
#define LPESIM_ASSIGN_KINDS(X)                                                                              \
  X(Linear) X(LinearUU) X(OrificeDp) X(OrificeFlow) X(Outflow) X(FillRate) X(SeriesNode) X(ValveArea)         \
  X(PumpRiseDp) X(PumpRiseHead) X(PumpVolume) X(PumpMass) X(PumpHead) X(PumpA) X(PumpB) X(PumpPhyd) X(Torque) \
  X(ShaftRate) X(DelayedPast) X(Copy) X(ChIn) X(ChProp) X(ChOut) X(ChGasMass) X(ChMassRate) X(ChPRate)        \
  X(TurbU) X(StPower) X(Spout) X(Ratio) X(PumpEta) X(PumpPower) X(ShaftNet) X(ChOF) X(ChGamma) X(ChPe)        \
  X(ChThrust) X(ChIsp) X(StWorkCh) X(StWorkSt) X(StEta) X(TurbPower) X(StarterP) X(EngOF) X(EngIsp)  \
  X(StrokeOpening) X(StabFp) X(StabFs) X(StabFd) X(StabXRate) X(StabVRate) X(ScheduleOpening)   \
  X(StarterFlow) X(Defined)
#define LPESIM_COUNT_KIND(K) +1
static_assert(0 LPESIM_ASSIGN_KINDS(LPESIM_COUNT_KIND) + 7 == static_cast<int>(OpKind::KindCount),
              "LPESIM_ASSIGN_KINDS must list every assigning kind of OpKind (all but General, the R kinds and End)");
#undef LPESIM_COUNT_KIND

// s + x[a] + x[b] + x[c], added one at a time from the left as the templated value's loop adds
// them (b, c < 0: absent), so that the sum is its sum bit for bit.
namespace op_detail {
[[gnu::always_inline]] inline double sum_in_order(double s, const double* x, int a, int b = -1, int c = -1) {
  s = s + x[a];
  if (b >= 0) s = s + x[b];
  if (c >= 0) s = s + x[c];
  return s;
}
}  // namespace op_detail

// The value each kind of op assigns to x[o.out]: its law on its operands; false where the op
// holds no closed form for the mode (the caller then takes the general path). One function per
// kind, so that a loop over ops of one kind (residuals) runs without dispatch.
template <OpKind K>
[[gnu::always_inline]] inline bool EngineModel::op_value(const PreparedOp& o, const double* x, const double* y,
                                                         const Context& c, OpScratch& s, double& v) const {
  using P = OpKind;
  if constexpr (K == P::LinearUU) {
    v = line::linear_form(x[o.a], o.sign, x[o.b]);
  } else if constexpr (K == P::Linear) {
    auto src = [&](uint8_t from, int i, double k) { return from == 0 ? x[i] : from == 1 ? y[i] : k; };
    v = line::linear_form(src(o.a_src, o.a, o.ka), o.sign, src(o.b_src, o.b, o.kb));
  } else if constexpr (K == P::OrificeDp || K == P::OrificeFlow) {
    if (!s.active[o.comp]) return false;
    const double a = o.b >= 0 ? x[o.b] : o.k[0];
    if constexpr (K == P::OrificeFlow) {
      v = orifice::flow_from_dp(x[o.a], a, o.k[1], o.k[2]);
    } else {
      if (a <= 0) return false;
      v = orifice::dp_from_flow(x[o.a], a, o.k[1], o.k[2]);
    }
  } else if constexpr (K == P::Outflow) {
    v = line::outflow(s.filled[o.comp], x[o.a]);
  } else if constexpr (K == P::FillRate) {
    v = line::fill_rate(s.active[o.comp] && !s.filled[o.comp], x[o.a], o.k[0]);
  } else if constexpr (K == P::SeriesNode) {
    if (!s.wet[o.comp]) return false;
    v = x[o.a];
  } else if constexpr (K == P::ValveArea) {
    v = valve::area(o.k[0], x[o.a]);
  } else if constexpr (K == P::PumpRiseDp) {
    if (!s.active[o.comp]) return false;
    v = pump::rise(o.k[0], x[o.a]);
  } else if constexpr (K == P::PumpRiseHead) {
    if (!s.active[o.comp]) return false;
    v = pump::head_of_rise(x[o.a], o.k[0]);
  } else if constexpr (K == P::PumpVolume) {
    v = pump::volume_flow(x[o.a], o.k[0]);
  } else if constexpr (K == P::PumpMass) {
    v = pump::mass_flow(x[o.a], o.k[0]);
  } else if constexpr (K == P::PumpHead) {
    v = pump::head(x[o.a], x[o.b], o.k[0], x[o.c]);
  } else if constexpr (K == P::PumpA) {
    v = pump::coef_a(o.k[0], y[o.a]);
  } else if constexpr (K == P::PumpB) {
    v = pump::coef_b(o.k[0], y[o.a]);
  } else if constexpr (K == P::PumpPhyd) {
    v = pump::hydraulic_power(x[o.a], x[o.b]);
  } else if constexpr (K == P::Torque) {
    v = shaft::torque(x[o.a], shaft::speed_in_torque(y[o.b], o.k[0], o.k[1]));
  } else if constexpr (K == P::ShaftRate) {  // as shaft_value
    v = c.mode->shaft_held ? 0.0 : shaft::acceleration(x[o.a], o.k[0]);
  } else if constexpr (K == P::DelayedPast) {
    v = c.delayed[o.a];
  } else if constexpr (K == P::Copy) {
    v = x[o.a];
  } else if constexpr (K == P::ChIn) {
    v = chamber::inflow(x[o.a], x[o.b]);
  } else if constexpr (K == P::ChProp) {
    if (o.a_src == 0) {
      v = chamber::property(o.k[0], table_.lookup(o.c, y[o.a], x[o.b]));
    } else {
      if (o.a_src == 1 || !s.have_props) {  // a run's first lookup (or a run entered midway)
        table_.lookup_all(y[o.a], x[o.b], s.props);
        s.have_props = true;
      }
      v = chamber::property(o.k[0], s.props[o.c]);
    }
  } else if constexpr (K == P::ChOut) {
    v = chamber::outflow(s.lit[o.comp], y[o.a], o.k[0], x[o.b], x[o.c]);
  } else if constexpr (K == P::ChGasMass) {
    v = chamber::gas_mass(y[o.a], o.k[0], x[o.b], x[o.c]);
  } else if constexpr (K == P::ChMassRate) {
    v = chamber::mass_rate(s.lit[o.comp], x[o.a], x[o.b]);
  } else if constexpr (K == P::ChPRate) {
    v = chamber::pressure_rate(x[o.a], x[o.b], o.k[0], x[o.c]);
  } else if constexpr (K == P::TurbU) {
    v = turbine::blade_speed(o.k[0], y[o.a]);
  } else if constexpr (K == P::StPower) {
    v = turbine::stage_power(x[o.a], x[o.b], x[o.c]);
  } else if constexpr (K == P::Spout) {
    v = gas::spouting_velocity(x[o.a], o.k[0]);
  } else if constexpr (K == P::Ratio) {
    if (x[o.b] == 0.0) return false;
    v = turbine::velocity_ratio(x[o.a], x[o.b]);
  } else if constexpr (K == P::PumpEta) {
    v = pump::efficiency(x[o.a], shaft::speed_in_torque(y[o.b], o.k[0], o.k[1]), o.ka, o.kb, o.k[2]);
  } else if constexpr (K == P::PumpPower) {
    v = pump::shaft_power(x[o.a], x[o.b], o.k[0]);
  } else if constexpr (K == P::ShaftNet) {  // shaft_value's sums, in its order
    v = op_detail::sum_in_order(0.0, x, o.a, o.b);
    v = v - x[o.c];
    if (o.d >= 0) v = v - x[o.d];
  } else if constexpr (K == P::ChOF) {
    v = chamber::mixture_ratio(x[o.a], x[o.b], o.k[0], o.k[1], o.k[2]);
  } else if constexpr (K == P::ChGamma) {
    v = gas::Gamma(x[o.a]);
  } else if constexpr (K == P::ChPe) {
    v = y[o.b] * gas::exit_pressure_ratio(x[o.a], x[o.c]);
  } else if constexpr (K == P::ChThrust) {
    v = chamber::thrust(s.lit[o.comp] != 0, x[o.a], y[o.b], o.k[0], o.k[1]);
  } else if constexpr (K == P::ChIsp) {
    v = chamber::specific_impulse(x[o.a], x[o.b], o.k[0], o.k[1]);
  } else if constexpr (K == P::StWorkCh) {
    v = gas::adiabatic_work(x[o.a], x[o.b], x[o.c], y[o.d], o.k[0], o.k[1]);
  } else if constexpr (K == P::StWorkSt) {
    v = gas::adiabatic_work(o.k[0], o.k[1], o.k[2], x[o.a], o.ka, o.kb);
  } else if constexpr (K == P::StEta) {
    v = gas::turbine_efficiency(x[o.a], o.k, o.ka);
  } else if constexpr (K == P::TurbPower) {  // turbine_value's sum, in its order
    v = op_detail::sum_in_order(0.0, x, o.a, o.b, o.c);
  } else if constexpr (K == P::StarterP) {
    v = starter::pressure(x[o.a], o.k[0], o.k[1], o.k[2], o.ka);
  } else if constexpr (K == P::EngOF) {  // performance_value's sums, in its order
    v = performance::per_flow(op_detail::sum_in_order(0.0, x, o.a, o.b), op_detail::sum_in_order(0.0, x, o.c, o.d), o.k[0]);
  } else if constexpr (K == P::EngIsp) {
    v = performance::per_flow(op_detail::sum_in_order(0.0, x, o.c), op_detail::sum_in_order(0.0, x, o.a, o.b), o.k[0]);
  } else if constexpr (K == P::StrokeOpening) {
    v = valve::stroke_opening<double>(y[o.a], o.k[0], o.k[1]);
  } else if constexpr (K == P::StabFp) {
    v = stabilizer::pressure_force(o.k[0], x[o.a]);
  } else if constexpr (K == P::StabFs) {
    v = stabilizer::spring_force(o.k[0], o.k[1], y[o.a]);
  } else if constexpr (K == P::StabFd) {
    v = stabilizer::damping_force(o.k[0], y[o.a]);
  } else if constexpr (K == P::StabXRate) {
    v = stabilizer::position_rate<double>(s.stop[o.comp] != 0, y[o.a]);
  } else if constexpr (K == P::StabVRate) {
    v = stabilizer::velocity_rate(s.stop[o.comp] != 0, x[o.a], x[o.b], x[o.c], o.k[0]);
  } else if constexpr (K == P::ScheduleOpening) {  // as valve_value
    v = el_[o.comp].spec->opening.at(c.t);
  } else if constexpr (K == P::StarterFlow) {  // as starter_value
    v = spec_.starter.flow_at(c.t);
  } else if constexpr (K == P::Defined) {
    v = defined_value<double>(eqs_[o.eq], PlainX{x, y}, c);
  } else {
    return false;  // General, and the residual-only kinds
  }
  return true;
}

// The residual of an op of kind K, (x[out] - value) / scale as its rs says; an op without a
// form for the mode falls back to the templated residual.
template <OpKind K>
[[gnu::always_inline]] inline double EngineModel::residual_of(const PreparedOp& o, const double* x, const double* y,
                                                              const Context& c, OpScratch& s) const {
  using P = OpKind;
  if constexpr (K == P::ROrifice) {  // as line_law
    if (!s.active[o.comp]) return orifice::closed_residual(x[o.a], o.ka, o.k[1]) * o.rs;
    return orifice::residual(x[o.a], x[o.b], o.c >= 0 ? x[o.c] : o.k[2], o.k[0], o.k[1]) * o.rs;
  } else if constexpr (K == P::RSpout) {  // as turbine_law
    return turbine::spout_residual(x[o.a], x[o.b], o.k[0]) * o.rs;
  } else if constexpr (K == P::RRatio) {
    return turbine::ratio_residual(x[o.a], x[o.b], x[o.c]) * o.rs;
  } else if constexpr (K == P::RMach) {  // as chamber_law
    return chamber::mach_residual(x[o.a], x[o.b], o.k[0]) * o.rs;
  } else if constexpr (K == P::RNodeWet) {  // as node_law
    if (s.wet[o.comp]) {  // node::net_inflow on at most two outflows
      double v = x[o.a];
      if (o.b >= 0) v = node::drain(v, x[o.b]);
      if (o.c >= 0) v = node::drain(v, x[o.c]);
      return v * o.rs;
    }
  } else {
    double v;
    if (op_value<K>(o, x, y, c, s, v)) return o.rs > 0 ? (x[o.out] - v) * o.rs : (v - x[o.out]) * -o.rs;
  }
  return reference_residual(o.eq, x, y, c);
}

#define LPESIM_RESIDUAL_KINDS(X) LPESIM_ASSIGN_KINDS(X) X(General) X(ROrifice) X(RNodeWet) X(RSpout) X(RRatio) X(RMach)

}  // namespace lpesim::model
