#pragma once
// The engine in residual form: every algebraic unknown is a named quantity with a unit, a
// typical scale and limits; every equation is a residual r_i(x, y, t) = 0 (scaled by its own
// typical size), and each state y_k has its rate as an unknown (y_k' = x[rate_k]), so the model
// is a semi-explicit DAE that any integrator can drive. Written once, templated on the scalar
// (double for values, ceres::Jet for exact Jacobians through the accessor type X).
//
// Discrete modes (which elements hold liquid, which chambers burn) come from the states
// (fill fractions, Eq. 27) and change the form of some equations; the sparsity is the union
// over modes, so a back end sees one fixed pattern.
#include <array>
#include <string>
#include <utility>
#include <vector>

#include "model/combustion_table.hpp"
#include "model/components/gas.hpp"
#include "model/components/orifice.hpp"
#include "model/components/pump.hpp"
#include "model/engine_spec.hpp"

namespace lpesim::model {

struct Variable {
  std::string name, unit;
  double scale = 1, lower = -1e300, upper = 1e300;
};

// The kind of an equation; its kinds are the components' (model/components/parts.hpp).
enum class EqKind : uint8_t;
// The kind of a prepared op (model/components/parts.hpp).
enum class OpKind : uint8_t;
// OpKind::General (parts.hpp checks it): no closed form prepared; a default PreparedOp's kind.
inline constexpr OpKind kOpGeneral = static_cast<OpKind>(54);
inline constexpr OpKind kOpEnd = static_cast<OpKind>(60);  // OpKind::End (parts.hpp checks it)
// A pressure that is an unknown, a state or a constant (model/components/parts.hpp).
struct PRef;

constexpr int kMaxEqVars = 10, kMaxEqStates = 4;

struct Eq {
  EqKind kind;
  int comp = -1, aux = 0;           // component index; sub-index (table column, delay slot...)
  int nv = 0, ns = 0;
  std::array<int, kMaxEqVars> v{};  // v[0] is the unknown the equation defines, if it defines one
  std::array<int, kMaxEqStates> s{};
  double scale = 1;
  double inv_scale = 1;  // 1 / scale, set once the model is built: residuals multiply by it
  // Constants of the hottest residuals kept inline (the full residual runs after every step,
  // and reaching them through the element and its spec costs more than the arithmetic).
  // Orifice: rho, m_t, fixed area, m_s.
  std::array<double, 4> k{};
};


struct Mode {
  std::vector<uint8_t> active, filled;  // per element: liquid at its inlet; liquid through it
  std::vector<uint8_t> wet;             // per node: liquid present (tank, or inflow element filled)
  std::vector<uint8_t> lit;             // per chamber
  // Per element: a diaphragm held at its open (+1) or closed (-1) stop: set by Hybrid::reset
  // (model/hybrid.hpp), which every integrator runs at its events.
  std::vector<int8_t> stop;
  // What update_mode computed the rest from: which elements with a fill fraction are full.
  std::vector<uint8_t> full;
  // The turbopump held at rest by its stop (speed 0, its rate 0) while the net torque would turn
  // it backwards: set and cleared by Hybrid::reset, like a diaphragm's stop.
  uint8_t shaft_held = 0;
  bool operator==(const Mode& o) const {
    return active == o.active && filled == o.filled && wet == o.wet && lit == o.lit && stop == o.stop &&
           shaft_held == o.shaft_held;
  }
};

// One step "solve equation eq for unknown out" of a nested plan, or one equation's residual,
// compiled by EngineModel::prepare: what its law reads (every index and constant), so the inner
// loops of the nested back end run without looking up the equation, its element or its spec.
// A plain record that only the model reads: what each kind computes is the law of its
// component (OpKind, model/components/parts.hpp); the op holds no arithmetic of its own. Steps
// whose form depends on the mode read the mode's flag for their component at run time (a plan
// may outlive a mode in tests).
struct PreparedOp {
  OpKind kind = kOpGeneral;  // no closed form prepared (EngineModel::solve_for)
  // Linear: 0 unknown, 1 state, 2 constant (in ka / kb). ChProp: 1 the first of a chamber's
  // run of lookups (it interpolates every column at once), 2 a later one of that run.
  uint8_t a_src = 0, b_src = 0;
  int eq = -1, out = -1, a = -1, b = -1, c = -1;
  int comp = -1;  // element or node whose mode flag the step reads
  int d = -1;     // a fourth operand
  double sign = 1, ka = 0, kb = 0;
  double k[3] = {0, 0, 0};
  // In EngineModel::residuals: the residual is (x[out] - value) / scale for rs = 1/scale, and
  // (value - x[out]) / scale for rs = -1/scale (as the equation writes it, bit for bit).
  double rs = 1;
};

struct Context {
  const Mode* mode = nullptr;
  double t = 0;
  const double* delayed = nullptr;  // value at t - tau of each delayed quantity (delay slots)
};

class EngineModel;
// A row set's generated code (compiled_sequences.hpp): r[dest[j]] = the residual of ops[j].
using CompiledRows = void (*)(const EngineModel& m, const PreparedOp* ops, const double* x, const double* y,
                              const Context& c, double* r);
// One row's generated code: the residual of its op o.
using CompiledRow = double (*)(const EngineModel& m, const PreparedOp& o, const double* x, const double* y,
                               const Context& c);

// The liquid network as a graph, for solvers that follow the liquid (no physics in it).
struct NetworkElement {
  std::string name;
  int from = -1, to = -1;                         // node indices
  int m_in = -1, m_out = -1, dp = -1;             // unknowns; m_out == m_in if it cannot fill
  int flow_eq = -1, dp_eq = -1, outflow_eq = -1;  // momentum law; dp definition; outflow rule
  std::vector<std::pair<int, int>> internal;      // (eq, var) computed from m_in before flow_eq
  int mode_elem = -1;                             // its index in Mode's per-element flags
};
struct NetworkNode {
  std::string name;
  bool boundary = false, source = false;          // tank/chamber; tank
  int p_var = -1, eq = -1;                        // internal nodes: pressure and its equation
  int in_elem = -1;                               // the first inflow (a merge has more)
  std::vector<int> out_elems;
};
struct Network {
  std::vector<NetworkElement> elements;
  std::vector<NetworkNode> nodes;
};

struct DelaySource {
  int var;      // unknown whose history is kept
  double tau;   // delay (s)
};

class EngineModel {
 public:
  EngineModel(EngineSpec sized_spec, CombustionTable table);

  const EngineSpec& spec() const { return spec_; }
  int n_unknowns() const { return static_cast<int>(vars_.size()); }
  int n_states() const { return static_cast<int>(states_.size()); }
  const std::vector<Variable>& unknowns() const { return vars_; }
  const std::vector<Variable>& states() const { return states_; }
  const std::vector<Eq>& equations() const { return eqs_; }
  const std::vector<std::string>& equation_names() const { return eq_names_; }
  const std::vector<int>& state_rate_var() const { return rate_var_; }
  const Network& network() const { return net_; }
  const std::vector<DelaySource>& delay_sources() const { return delays_; }
  // (eq, var) of every equation outside the liquid network: each defines its v[0].
  std::vector<std::pair<int, int>> definitions() const;
  int find_unknown(const std::string& name) const;  // -1 if absent
  int find_state(const std::string& name) const;

  Mode mode_from_states(const double* y) const;
  // The same, reusing m's storage; true if m changed (false also when m was already current).
  bool update_mode(const double* y, Mode& m) const;
  // The paper's variable limits, imposed on the states before each step.
  // Returns how many states it moved; counts (one per state, or null) adds one for each.
  int apply_limits(double* y, long* counts = nullptr) const;
  std::vector<double> initial_states() const;
  std::vector<double> initial_unknowns() const;  // a rest guess: flows 0, pressures ambient
  // Time kinks of the inputs (valve schedules, starter profile).
  std::vector<double> breakpoints() const;

  // The design point (from the sizing data, not from a solver): states and unknowns.
  std::vector<double> design_states() const;
  std::vector<double> design_unknowns() const;  // at design_time()
  // The same with the inputs (valve openings) read at time t: a scenario that changes a valve
  // after the design time starts from the design point of the inputs before the change.
  std::vector<double> design_unknowns_at(double t) const;
  double design_time() const;  // a time after every start transient of the inputs

  template <class T, class X>
  T residual(const Eq& q, const X& x, const Context& c) const;

  // Residual i, and all of them, through prepared ops (prepared_ops.cpp), bit for bit the
  // templated residual<double>, which reference_residual evaluates.
  double residual(int i, const double* x, const double* y, const Context& c) const;
  void residuals(const double* x, const double* y, const Context& c, double* r) const;
  double reference_residual(int i, const double* x, const double* y, const Context& c) const;
  // Residuals of rows[k] into r[k], k < n: residual(rows[k]) for each (a nested solve's final
  // check of the rows its plan did not leave exact, see defines).
  void residual_rows(const int* rows, int n, const double* x, const double* y, const Context& c, double* r) const;
  // The same rows compiled once (prepare_rows): their residual ops grouped by kind, so that
  // residual_set runs one dispatch per kind instead of one per row, bit for bit residual_rows.
  // residuals() is residual_set on the set of every row.
  struct RowSet {
    std::vector<PreparedOp> ops;
    std::vector<int> pos;  // ops[j] is the residual of rows[pos[j]]
    struct Group {
      OpKind kind;
      int end;  // ops of this kind: from the previous group's end to this one
    };
    std::vector<Group> groups;
    // Appends op as the residual of rows[p]; ops of one kind must be pushed one after another.
    void push(const PreparedOp& op, int p) {
      ops.push_back(op);
      pos.push_back(p);
      if (groups.empty() || groups.back().kind != op.kind) groups.push_back({op.kind, 0});
      groups.back().end = static_cast<int>(ops.size());
    }
  };
  RowSet prepare_rows(const int* rows, int n) const;
  const RowSet& every_row() const { return res_; }  // residuals()' set (each op's row is its eq)
  void residual_set(const RowSet& s, const double* x, const double* y, const Context& c, double* r) const;
  // True iff solving equation i for var evaluates the equation's own definition U(v[0]) = f
  // (var is v[0], and i is no law): the value solve_for or a prepared step assigns is then the f
  // that residual i subtracts, computed by the same op from the same operands, so residual i is
  // exactly zero there while the unknowns it reads keep their values. Also, in mode (null: not
  // known), the balance of a series node that is wet there, solved for its outflow: the outflow
  // is set to the inflow, and the balance, inflow minus outflow, is then x - x = 0.
  bool defines(int i, int var, const Mode* mode) const;
  // Per equation: 1 if its partials with respect to the unknowns (states = false) or to the
  // states (states = true) are the same at every point of c's mode, x, y and t alike, so a
  // Jacobian may keep them from one evaluation to the next while the mode holds. Proved by an
  // abstract interpretation of the residual at (x, y, c) (model/tracked_scalar.hpp), not by
  // sampling: constant_partials.cpp says the rules. Any point of the mode gives the same answer.
  std::vector<uint8_t> constant_partials(const double* x, const double* y, const Context& c, bool states) const;
  // Solves equation i for unknown var in closed form where the model has one; false otherwise.
  bool solve_for(int i, int var, double* x, const double* y, const Context& c) const;
  // solve_for on eq[k], var[k] in turn up to the first without a closed form; returns how many
  // were solved. The inner loops of the nested back end run through it.
  int solve_sequence(const int* eq, const int* var, int n, double* x, const double* y, const Context& c) const;
  // The same steps compiled once (per plan) into PreparedOps; solve_prepared then does exactly
  // what solve_sequence does on them, in the same floating-point operations.
  PreparedOp prepare(int eq, int var) const;
  int solve_prepared(const PreparedOp* ops, int n, double* x, const double* y, const Context& c) const;
  // The same on ops up to the first of kind OpKind::End (end_op()), which the caller keeps after
  // its sequence: no count to test at every op. Returns how many it solved, as solve_prepared.
  int solve_prepared_to_end(const PreparedOp* ops, double* x, const double* y, const Context& c) const;
  static PreparedOp end_op() {
    PreparedOp o;
    o.kind = kOpEnd;
    return o;
  }
  // Marks runs of one chamber's table lookups so that each run locates its cell once (what a
  // prepared sequence computes is unchanged, bit for bit).
  static void link_lookups(PreparedOp* ops, int n);

  struct HistoryColumn {
    std::string name;
    int var = -1, state = -1;
  };
  // The standard history columns (t_s excluded), then every state.
  std::vector<HistoryColumn> history_columns() const;

 private:
  struct Elem;
  struct Node;
  struct Chamber;
  struct Stage;
  void build();
  void build_turbopump();  // only if the file has one (EngineSpec::turbopump)
  // Each component kind declares its unknowns, states and equations in its own file under
  // model/components/; build() calls them in the model's numbering order.
  void add_line_unknowns(int elem);                                 // line.cpp
  void add_orifice_equation(int elem, NetworkElement& ne);
  void add_line_equations(int elem, NetworkElement& ne);
  void add_valve_unknowns(int elem);                                // valve.cpp
  void add_valve_equations(int elem);
  void add_stabilizer_unknowns(int elem);                           // stabilizer.cpp
  void add_stabilizer_equations(int elem);
  void add_regulator_unknowns(int elem);                            // regulator.cpp
  void add_regulator_equations(int elem);
  void add_pump_unknowns(int elem);                                 // pump_element.cpp
  void add_pump_flow_equations(int elem, NetworkElement& ne);
  void add_pump_power_equations(int elem);
  void add_node_unknown(int node);                                  // node.cpp
  void add_node_equation(int node);
  void add_chamber_state(int chamber);                              // chamber.cpp
  void add_chamber(int chamber);
  void add_turbine_speed();                                         // turbine.cpp
  void add_turbine_stages(double design_pump_power_W);
  void add_starter();                                               // starter.cpp
  void add_shaft(double design_pump_power_W);                       // shaft.cpp
  // [engine] scaling = "startup": the typical scales of the unknowns and residuals at start-up
  // magnitudes instead of design ones (engine_model.cpp says the rule). Run at the end of build.
  void apply_startup_scaling();
  // [lo, hi]: a box that holds every root the equations can have (not what is expected of one:
  // the global back ends project their trial points into it) and inside which every residual is
  // finite. tests/scenario_test.cpp checks the first along every committed scenario.
  int add_var(const std::string& name, const std::string& unit, double scale, double lo = -1e300, double hi = 1e300);
  int add_state(const std::string& name, const std::string& unit, double scale, double lo, double hi, double rate_time_s);
  int add_eq(EqKind k, int comp, std::initializer_list<int> vars, std::initializer_list<int> states, double scale,
             const std::string& name, int aux = 0);
  template <class T, class X>
  T pressure(const PRef& p, const X& x) const;
  // f of an equation that defines its first unknown, U(v[0]) = f (see engine_residual.hpp).
  template <class T, class X>
  T defined_value(const Eq& q, const X& x, const Context& c) const;
  // The definitions of each component kind (model/components/<kind>_residual.hpp), inlined
  // into defined_value so that the dispatch by kind stays one switch (the closed forms' path).
  template <class T, class X>
  [[gnu::always_inline]] inline T line_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T valve_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T pump_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T stabilizer_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T regulator_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T chamber_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T turbine_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T starter_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T shaft_value(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T performance_value(const Eq& q, const X& x, const Context& c) const;
  // ---- [controller] (model/controller.cpp, components/controller_residual.hpp) ----
  void add_controller_states();     // after the chambers' states, before the valves' equations
  void add_controller_equations();
  void controller_initial(double* y, bool design) const;  // its states at rest or at design
  template <class T, class X>
  [[gnu::always_inline]] inline T controller_value(const Eq& q, const X& x, const Context& c) const;
  struct Ctrl {
    int elem = -1, chamber = -1;    // the valve it drives, the chamber it measures
    int p_meas = -1, pos = -1, integral = -1, command = -1, setpoint = -1, t_sample = -1;  // states
  };
  Ctrl ctrl_;
  // ---- end [controller] ----
  // The laws that define no unknown, in residual form before the 1/scale (<kind>_residual.hpp):
  // the drop's definition and the orifice law, the pump's rise, a node's balance, the nozzle's
  // Mach relation, the stage's spouting velocity and velocity ratio.
  template <class T, class X>
  [[gnu::always_inline]] inline T line_law(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T pump_law(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T node_law(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T chamber_law(const Eq& q, const X& x, const Context& c) const;
  template <class T, class X>
  [[gnu::always_inline]] inline T turbine_law(const Eq& q, const X& x, const Context& c) const;
  // Their closed forms (<kind>_residual.hpp), inlined into solve_closed_form.
  [[gnu::always_inline]] inline bool line_solve(const Eq& q, int var, double* x, const double* y, const Context& c) const;
  [[gnu::always_inline]] inline bool pump_solve(const Eq& q, int var, double* x, const double* y, const Context& c) const;
  [[gnu::always_inline]] inline bool node_solve(int i, const Eq& q, int var, double* x, const double* y, const Context& c) const;
  // Node balance q (wet in mode) of a series node, one inflow and one outflow, for var its
  // outflow: node_solve passes the inflow on, x[var] = x[inflow] (node_residual.hpp).
  [[gnu::always_inline]] inline bool passes_on(const Eq& q, int var, const Mode& mode) const;
  [[gnu::always_inline]] inline bool turbine_solve(const Eq& q, int var, double* x, const double* y, const Context& c) const;
  // The arrangement of the drop's definition that gives unknown var (line_residual.hpp).
  [[gnu::always_inline]] inline bool drop_form(const Elem& e, int var, const PRef*& a, double& sign, const PRef*& b) const;
  template <class T, class X>
  T w_eff(const X& x) const;  // the shaft speed in the torques, bounded below (shaft_residual.hpp)
  void prepare_definition(const Eq& q, PreparedOp& op) const;  // the Defined forms of prepare
  struct OpScratch;  // what one pass over prepared ops reads of the mode (parts.hpp)
  // The generated straight-line sequences (compiled_sequences.hpp) call op_value with OpScratch.
  friend struct CompiledSequences;
  template <OpKind K>
  bool op_value(const PreparedOp& o, const double* x, const double* y, const Context& c, OpScratch& s, double& v) const;
  template <OpKind K>
  double residual_of(const PreparedOp& o, const double* x, const double* y, const Context& c, OpScratch& s) const;
  void prepare_residuals();  // res_, res_pos_
  [[gnu::noinline]] double residual_dispatched(int i, const PreparedOp& o, const double* x, const double* y,
                                               const Context& c) const;  // residual(i) without generated code
  template <bool to_end>  // solve_prepared (to_end false: n ops) and solve_prepared_to_end
  int run_prepared(const PreparedOp* ops, const PreparedOp* end, double* x, const double* y, const Context& c) const;
  template <bool by_eq>  // residuals and residual_set (prepared_ops.cpp)
  void residual_groups(const RowSet& set, const double* x, const double* y, const Context& c, double* r) const;
  [[gnu::always_inline]] inline bool solve_closed_form(int i, int var, double* x, const double* y, const Context& c) const;
  [[gnu::noinline]] bool solve_node_balance(int i, int var, double* x, const double* y, const Context& c) const;  // node.cpp

  EngineSpec spec_;
  CombustionTable table_;
  std::vector<Variable> vars_, states_;
  std::vector<Eq> eqs_;
  // Every equation's residual as a prepared op, grouped by kind (residuals() runs these after
  // every step; res_.pos[j] is op j's equation); the templated residual<double> is the
  // reference they reproduce bit for bit.
  RowSet res_;
  std::vector<int> res_pos_;  // equation i's op is res_.ops[res_pos_[i]]
  CompiledRows res_compiled_ = nullptr;  // res_ as generated code, if the program holds its shape
  const CompiledRow* row_compiled_ = nullptr;  // per equation, its row of res_ as generated code
  std::vector<std::string> eq_names_;
  std::vector<int> rate_var_;
  std::vector<uint8_t> network_eq_;
  Network net_;
  std::vector<DelaySource> delays_;





  std::vector<Elem> el_;
  std::vector<Node> nd_;
  std::vector<Chamber> ch_;
  std::vector<Stage> st_;
  std::vector<int> order_;  // elements in liquid order (from the tanks)
  // update_mode's walk along order_, with only what it reads (it runs every time step).
  struct ModeStep {
    int elem, from, to, fill_state;
    bool to_chamber;
    bool first_in = true;  // the first of its node's inflows (a merge's others OR into its wet flag)
  };
  std::vector<ModeStep> mode_steps_;
  std::vector<uint8_t> tank_node_;  // per node: a tank, so always wet
  std::vector<int> fill_states_;    // the fill-fraction states, in mode_steps_ order
  // apply_limits' data, contiguous: the state bounds (the stops are hybrid.hpp's).
  std::vector<double> state_lo_, state_hi_;
  int w_state_ = -1, u_ = -1, m3_ = -1, p3_ = -1, P_turb_ = -1, TQ_net_ = -1, w_rate_ = -1, of_e_ = -1, isp_e_ = -1;
  double cstar3_ = 0;
  std::vector<int> tank_elems_ox_, tank_elems_fu_;
};

}  // namespace lpesim::model

#include "model/engine_residual.hpp"
