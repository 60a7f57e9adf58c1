#pragma once
// Compiled sequences: a nested plan's prepared sequence (EngineModel::prepare, one record per
// step "solve equation e for unknown v") as straight-line C++, generated at build time for the
// sequences of the engines it is given (experiments/codegen_main.cpp; CMake's
// LPESIM_COMPILED_ENGINES) and linked into the programs. A compiled function holds what the
// records' structure fixes as constants: each op's kind, its indices and its sources. The laws'
// constants it reads from the records at run time, and each op calls EngineModel::op_value, the
// function the interpreter (prepared_ops.cpp) calls: so it runs the same floating-point
// operations on the same operands, bit for bit, for any record of its shape (the tests check
// it). It saves the interpreter's dispatch and its loads of indices, about a third of the
// sequences' instructions. A sequence of another shape runs through the interpreter.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "model/engine_model.hpp"

namespace lpesim::model {

// The structure of n ops: per op its kind, a, b, c, d, out, comp, a_src, b_src and eq, the
// fields a compiled sequence holds as constants.
std::vector<int> sequence_shape(const PreparedOp* ops, int n);
inline constexpr int kShapeFields = 10;

// Runs ops[first], ..., up to the end of its sequence, as EngineModel::solve_prepared_to_end on
// ops + first; returns what that returns.
using CompiledSequence = int (*)(const EngineModel& m, const PreparedOp* ops, int first, double* x, const double* y,
                                 const Context& c);
// A generated function (or table) and the shape it was generated for.
template <class Code>
struct CompiledEntry {
  const int* shape;
  int shape_size;
  Code run;
};
using CompiledSequenceEntry = CompiledEntry<CompiledSequence>;
// The generated translation unit registers its table at static initialisation.
void register_compiled_sequences(const CompiledSequenceEntry* entries, int n);
// The compiled function of a sequence of exactly this shape; null if there is none or compiled
// sequences are off.
CompiledSequence find_compiled_sequence(const std::vector<int>& shape);
int compiled_sequence_count();  // how many are registered
// On unless the environment has LPESIM_COMPILED_SEQUENCES=0 (for A/B timing); tests switch it.
void set_compiled_sequences(bool on);
bool compiled_sequences_on();

// While set, every sequence an engine system prepares is passed to it (the generator records
// the sequences of a start-up this way).
using SequenceRecorder = std::function<void(const PreparedOp* ops, int n)>;
void set_sequence_recorder(SequenceRecorder r);
void record_sequence(const PreparedOp* ops, int n);

// The same for a set of rows (EngineModel::RowSet): r[dest[j]] = the residual of ops[j], as
// EngineModel::residual_set (dest = the set's pos) or residuals (dest = each op's eq) compute it.
std::vector<int> rows_shape(const PreparedOp* ops, const int* dest, int n);
using CompiledRowsEntry = CompiledEntry<CompiledRows>;
void register_compiled_rows(const CompiledRowsEntry* entries, int n);
CompiledRows find_compiled_rows(const std::vector<int>& shape);
using RowsRecorder = std::function<void(const PreparedOp* ops, const int* dest, int n)>;
void set_rows_recorder(RowsRecorder r);
void record_rows(const PreparedOp* ops, const int* dest, int n);
std::string rows_source(const PreparedOp* ops, const int* dest, int n, const std::string& name);

// Per row of an every-row set (EngineModel::residual(i)): table[i] is the code of row i, the op
// whose eq is i. Keyed by the set's rows_shape (dest = each op's eq).
using CompiledRowTableEntry = CompiledEntry<const CompiledRow*>;  // run: the table
void register_compiled_row_tables(const CompiledRowTableEntry* entries, int n);
const CompiledRow* find_compiled_row_table(const std::vector<int>& shape);
std::string row_source(const PreparedOp& o, const std::string& name);

// The C++ source of a static member function `name` of struct CompiledSequences (a friend of
// EngineModel) that runs n ops of this shape from `first`, as a CompiledSequence.
std::string sequence_source(const PreparedOp* ops, int n, const std::string& name);

}  // namespace lpesim::model
