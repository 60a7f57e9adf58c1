#include "model/compiled_sequences.hpp"

#include <cstdlib>
#include <cstring>
#include <unordered_map>

#include "model/prepared_op_value.hpp"

namespace lpesim::model {

namespace {

struct Registry {
  std::unordered_map<uint64_t, std::vector<CompiledSequenceEntry>> by_hash;
  std::unordered_map<uint64_t, std::vector<CompiledRowsEntry>> rows_by_hash;
  std::unordered_map<uint64_t, std::vector<CompiledRowTableEntry>> tables_by_hash;
  int count = 0;
  bool on = [] {
    const char* e = std::getenv("LPESIM_COMPILED_SEQUENCES");
    return !(e && std::strcmp(e, "0") == 0);
  }();
  SequenceRecorder recorder;
  RowsRecorder rows_recorder;
};

Registry& registry() {
  static Registry r;
  return r;
}

uint64_t hash_shape(const int* s, int n) {  // FNV-1a over the ints
  uint64_t h = 1469598103934665603ull;
  for (int i = 0; i < n; ++i) {
    h ^= static_cast<uint32_t>(s[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// The name of kind k in the generated code (the residual kinds: every kind but End).
const char* residual_kind_name(OpKind k) {
  switch (k) {
#define LPESIM_NAME(K) \
  case OpKind::K:      \
    return #K;
    LPESIM_RESIDUAL_KINDS(LPESIM_NAME)
#undef LPESIM_NAME
    default:
      return nullptr;  // End: the templated residual
  }
}

// The same of an assigning kind (they come first in OpKind, as run_prepared's table has them);
// null for General, which holds no closed form (the general path).
const char* kind_name(OpKind k) {
  return static_cast<int>(k) < static_cast<int>(kOpGeneral) ? residual_kind_name(k) : nullptr;
}

template <class Entry>
const Entry* find_in(const std::unordered_map<uint64_t, std::vector<Entry>>& map, const std::vector<int>& shape) {
  const int n = static_cast<int>(shape.size());
  auto it = map.find(hash_shape(shape.data(), n));
  if (it == map.end()) return nullptr;
  for (const Entry& e : it->second)
    if (e.shape_size == n && std::equal(shape.begin(), shape.end(), e.shape)) return &e;
  return nullptr;
}

template <class Entry>
void add_to(std::unordered_map<uint64_t, std::vector<Entry>>& map, const Entry* entries, int n) {
  for (int i = 0; i < n; ++i) map[hash_shape(entries[i].shape, entries[i].shape_size)].push_back(entries[i]);
  registry().count += n;
}

// The code of a shape in map, or null (none, or compiled code is off).
template <class Entry>
auto code_of(const std::unordered_map<uint64_t, std::vector<Entry>>& map, const std::vector<int>& shape)
    -> decltype(Entry::run) {
  if (!registry().on) return nullptr;
  const Entry* e = find_in(map, shape);
  return e ? e->run : nullptr;
}

// The structural fields of op o, in the shapes' order.
void push_fields(std::vector<int>& s, const PreparedOp& o) {
  s.insert(s.end(), {static_cast<int>(o.kind), o.a, o.b, o.c, o.d, o.out, o.comp, o.a_src, o.b_src, o.eq});
}

// A copy of the record `from` (o's) with its structural fields as constants, named o.
std::string record_with_constants(const PreparedOp& o, const std::string& from) {
  auto num = [](int v) { return std::to_string(v); };
  return "      PreparedOp o = " + from + ";\n      o.a = " + num(o.a) + "; o.b = " + num(o.b) + "; o.c = " +
         num(o.c) + "; o.d = " + num(o.d) + "; o.out = " + num(o.out) + "; o.comp = " + num(o.comp) +
         "; o.a_src = " + num(o.a_src) + "; o.b_src = " + num(o.b_src) + "; o.eq = " + num(o.eq) + ";\n";
}

}  // namespace

std::vector<int> sequence_shape(const PreparedOp* ops, int n) {
  std::vector<int> s;
  s.reserve(static_cast<size_t>(n) * kShapeFields);
  for (int i = 0; i < n; ++i) push_fields(s, ops[i]);
  return s;
}

std::vector<int> rows_shape(const PreparedOp* ops, const int* dest, int n) {
  std::vector<int> s;
  s.reserve(static_cast<size_t>(n) * (kShapeFields + 1));
  for (int i = 0; i < n; ++i) {
    push_fields(s, ops[i]);
    s.push_back(dest[i]);
  }
  return s;
}

void register_compiled_rows(const CompiledRowsEntry* entries, int n) { add_to(registry().rows_by_hash, entries, n); }

CompiledRows find_compiled_rows(const std::vector<int>& shape) { return code_of(registry().rows_by_hash, shape); }

void register_compiled_row_tables(const CompiledRowTableEntry* entries, int n) {
  add_to(registry().tables_by_hash, entries, n);
}

const CompiledRow* find_compiled_row_table(const std::vector<int>& shape) {
  return code_of(registry().tables_by_hash, shape);
}

// What EngineModel::residual(i) does on its row's op, with the op's structure as constants.
std::string row_source(const PreparedOp& o, const std::string& name) {
  std::string s = "static double " + name +
                  "(const EngineModel& m, const PreparedOp& rec, const double* x, const double* y, const Context& c) {\n";
  if (const char* kn = residual_kind_name(o.kind)) {
    s += "  EngineModel::OpScratch s(*c.mode);\n" + record_with_constants(o, "rec");
    s += std::string("  return m.residual_of<OpKind::") + kn + ">(o, x, y, c, s);\n}\n";
  } else {
    s += "  (void)rec;\n  return m.reference_residual(" + std::to_string(o.eq) + ", x, y, c);\n}\n";
  }
  return s;
}

void set_rows_recorder(RowsRecorder rec) { registry().rows_recorder = std::move(rec); }
void record_rows(const PreparedOp* ops, const int* dest, int n) {
  if (registry().rows_recorder) registry().rows_recorder(ops, dest, n);
}

// What EngineModel::residual_groups does on these rows, unrolled in the set's order (one
// scratch for the set, so a chamber's linked lookups share their cell as there).
std::string rows_source(const PreparedOp* ops, const int* dest, int n, const std::string& name) {
  std::string s = "static void " + name +
                  "(const EngineModel& m, const PreparedOp* ops, const double* x, const double* y, const Context& c, "
                  "double* r) {\n  EngineModel::OpScratch s(*c.mode);\n";
  for (int i = 0; i < n; ++i) {
    const PreparedOp& o = ops[i];
    const std::string d = std::to_string(dest[i]);
    s += "    {\n";
    if (const char* kn = residual_kind_name(o.kind)) {
      s += record_with_constants(o, "ops[" + std::to_string(i) + "]");
      s += std::string("      r[") + d + "] = m.residual_of<OpKind::" + kn + ">(o, x, y, c, s);\n";
    } else {
      s += "      r[" + d + "] = m.reference_residual(" + std::to_string(o.eq) + ", x, y, c);\n";
    }
    s += "    }\n";
  }
  s += "  (void)m; (void)ops; (void)x; (void)y; (void)r; (void)s;\n}\n";
  return s;
}

void register_compiled_sequences(const CompiledSequenceEntry* entries, int n) { add_to(registry().by_hash, entries, n); }

CompiledSequence find_compiled_sequence(const std::vector<int>& shape) { return code_of(registry().by_hash, shape); }

int compiled_sequence_count() { return registry().count; }
void set_compiled_sequences(bool on) { registry().on = on; }
bool compiled_sequences_on() { return registry().on; }
void set_sequence_recorder(SequenceRecorder rec) { registry().recorder = std::move(rec); }
void record_sequence(const PreparedOp* ops, int n) {
  if (registry().recorder) registry().recorder(ops, n);
}

// What run_prepared<true> does on these ops, unrolled: each op its op_value on a copy of its
// record whose structural fields are constants (the compiler folds them), the general path
// (solve_for) where op_value has no closed form; `first` enters the run midway, as the
// interpreter's ops + first does.
std::string sequence_source(const PreparedOp* ops, int n, const std::string& name) {
  auto num = [](int v) { return std::to_string(v); };
  std::string s = "static int " + name +
                  "(const EngineModel& m, const PreparedOp* ops, int first, double* x, const double* y, "
                  "const Context& c) {\n"
                  "  EngineModel::OpScratch s(*c.mode);\n"
                  "  double v;\n"
                  "  switch (first) {\n";
  for (int i = 0; i < n; ++i) {
    const PreparedOp& o = ops[i];
    const std::string I = num(i), out = num(o.out);
    const std::string general = "m.solve_for(" + num(o.eq) + ", " + out + ", x, y, c)";
    s += "    case " + I + ": {\n";
    if (const char* kn = kind_name(o.kind)) {
      s += record_with_constants(o, "ops[" + I + "]");
      s += std::string("      if (m.op_value<OpKind::") + kn + ">(o, x, y, c, s, v)) x[" + out + "] = v;\n";
      s += "      else if (!" + general + ") return " + I + " - first;\n";
    } else {
      s += "      if (!" + general + ") return " + I + " - first;\n";
    }
    s += "    }\n      [[fallthrough]];\n";
  }
  s += "    default:\n      break;\n  }\n  (void)v;\n  return " + num(n) + " - first;\n}\n";
  return s;
}

}  // namespace lpesim::model
