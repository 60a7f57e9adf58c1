#include "solvers/backends/line_search.hpp"

namespace lpesim::solvers::nwt {

// armijo, nonmonotone and none. From (z, r) along d; on success (zt, rt) hold the accepted point.
// f_ref is the nonmonotone reference max_j f(z_{k-j}) (unused by armijo, whose reference is
// f(z)); free_step: accept the full step if its residual is finite (nonmonotone start).
LineSearchOutcome backtracking_search(ScaledSystem& P, const LineSearchOptions& o, double f_ref, bool free_step,
                                      const std::vector<double>& z, const std::vector<double>& r,
                                      const std::vector<double>& d, std::vector<double>& zt, std::vector<double>& rt) {
  const int n = P.n();
  const double f0 = half_sq(r);
  const bool nonmonotone = o.kind == Globalisation::Nonmonotone;
  LineSearchOutcome out;
  double lambda = 1.0;
  for (;;) {
    for (int i = 0; i < n; ++i) zt[i] = z[i] + lambda * d[i];
    P.project(zt.data());  // the bounds, in scaled units (scaled_system.hpp)
    const bool finite = P.residual(zt.data(), rt.data());
    if (o.kind == Globalisation::None) {
      out.ok = finite;
      out.lambda = 1.0;
      if (!finite) out.term = Termination::InvalidValue, out.why = "residual not finite after the full step";
      return out;
    }
    if (free_step && out.backtracks == 0 && finite) {
      out.ok = true;
      out.lambda = 1.0;
      out.free = true;
      return out;
    }
    double ft = finite ? half_sq(rt) : std::numeric_limits<double>::infinity();
    // f_ref - 2 armijo lambda f0, written so that f_ref = f0 (memory 0) is armijo's test to the bit.
    const double bound = (1.0 - 2.0 * o.armijo * lambda) * f0;
    const bool sufficient = ft <= (nonmonotone ? (f_ref - f0) + bound : bound);
    if (finite && sufficient) {
      out.ok = true;
      out.lambda = lambda;
      return out;
    }
    double next;
    if (!std::isfinite(ft)) {
      next = 0.1 * lambda;
    } else {
      // Quadratic through phi(0) = f0, phi'(0) = -2 f0, phi(lambda) = ft.
      const double c = (ft - f0 + 2.0 * f0 * lambda) / (lambda * lambda);
      next = c > 0.0 ? f0 / c : 0.5 * lambda;
      next = std::clamp(next, 0.1 * lambda, 0.5 * lambda);
    }
    ++out.backtracks;
    if (next < o.min_step) {
      out.ok = false;
      out.lambda = lambda;
      out.term = Termination::Stagnation, out.why = (nonmonotone ? "nonmonotone line search failed: no f = 0.5|r|^2 below the reference " + sci(f_ref) +
                                   " (max over the last " + std::to_string(o.memory + 1) + " accepted; f(z) = " +
                                   sci(f0) + ") less 2 armijo lambda f(z), armijo " + sci(o.armijo)
                             : "line search failed: no sufficient decrease of 0.5|r|^2 (armijo " + sci(o.armijo) + ")") +
                " after " + std::to_string(out.backtracks) + " backtracks, next step fraction " + sci(next) +
                " < min_step " + sci(o.min_step);
      return out;
    }
    lambda = next;
  }
}

std::vector<OptionDoc> line_search_docs() {
  OptionDoc ls = choice_option(
      "line_search", "natural", {"natural", "armijo", "nonmonotone", "none"},
      "natural: Deuflhard's damping by the natural monotonicity test |dxbar| <= (1 - lambda/4) |dx| on "
      "simplified corrections in scaled unknowns (NLEQ-ERR; invariant under equation scaling); armijo: "
      "backtracking on 0.5|r|^2; nonmonotone: Grippo-Lampariello-Lucidi backtracking, f(z + lambda d) <= "
      "max of f over the last nonmonotone_memory + 1 accepted points - 2 armijo lambda f(z); none: full steps "
      "(the old values true and false mean armijo and none)");
  // Before the choice existed the option was a boolean: true was the Armijo search.
  for (const char* t : {"true", "1", "yes", "on"}) ls.aliases[t] = "armijo";
  for (const char* f : {"false", "0", "no", "off"}) ls.aliases[f] = "none";
  return {
      ls,
      real_option("armijo", "1e-4", fraction(),
                  "sufficient-decrease constant of the Armijo and nonmonotone tests, in (0, 1) (line_search=armijo, "
                  "nonmonotone)"),
      real_option("min_step", "1e-8", fraction(),
                  "smallest damping factor lambda tried before the step is reported as failed (natural, armijo, "
                  "nonmonotone)"),
      integer_option("nonmonotone_memory", "10", at_least(0),
                     "M >= 0: the nonmonotone reference is the max of 0.5|r|^2 over the last M + 1 accepted points of "
                     "the solve (0 is the Armijo test) (line_search=nonmonotone only)"),
      integer_option("nonmonotone_start", "0", at_least(0),
                     "K >= 0: the first K iterations of a solve take the full step whenever its residual is finite, "
                     "their 0.5|r|^2 entering the memory; if a search fails later, a watchdog returns once to the "
                     "accepted point with the least 0.5|r|^2 and continues without free steps "
                     "(line_search=nonmonotone only)"),
  };
}

LineSearchOptions read_line_search(const OptionValues& o) {
  LineSearchOptions ls;
  const std::string v = o.text("line_search");
  ls.kind = v == "natural"   ? Globalisation::Natural
            : v == "armijo"  ? Globalisation::Armijo
            : v == "nonmonotone" ? Globalisation::Nonmonotone
                             : Globalisation::None;
  ls.armijo = o.real("armijo");
  ls.min_step = o.real("min_step");
  ls.memory = o.integer("nonmonotone_memory");
  ls.free_steps = o.integer("nonmonotone_start");
  return ls;
}

std::vector<OptionDoc> newton_docs() {
  std::vector<OptionDoc> d = {scaled::tolerance_doc(), scaled::max_iterations_doc()};
  for (auto& o : line_search_docs()) d.push_back(o);
  return d;
}

}  // namespace lpesim::solvers::nwt
