// kkt_dump.hpp - KKT matrices written to files, so that they can be factorized offline.
//
// File layout (little endian, no padding), one matrix per file:
//   8 bytes   magic "KKTLT01\n"
//   int32     n, the rows (and columns)
//   int32     constraints: the rows of the NLP's constraints; a KKT matrix at a point where the
//             problem is regular has exactly this many negative eigenvalues
//   int64     factorization, the 1-based number of this factorization in the solve
//   int64     nz, the entries
//   int32[nz] rows, 0-based; int32[nz] columns, 0-based, row >= column (the lower triangle)
//   double[nz] values; an entry listed twice stands for the sum of its values
// These are the triplets Ipopt hands its linear solver, regularization included.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace nlsolve {

struct KktMatrix {
  int n = 0;
  int constraints = 0;
  long factorization = 0;
  std::vector<int> row, col;   // 0-based, row >= col
  std::vector<double> val;
};

// Writes the matrix given by 1-based triplets (either triangle) to path, by way of path.tmp, and
// never over an existing file (the first solve that names a file keeps it). Returns false with err
// set when the file exists or cannot be written.
bool write_kkt_dump(const std::string& path, int n, int constraints, long factorization, long nz,
                    const int* irn, const int* icn, const double* a, std::string& err);
// Which factorizations a solve writes (kkt_dump, kkt_dump_at) and its constraint count.
struct KktDumpSetup {
  std::string prefix;         // empty: no dumps
  std::vector<long> at;       // 1-based factorization numbers
  int constraints = 0;
};
// Writes factorization `number` to PREFIX-number.kkt when setup lists it (a failure is one line on
// stderr: the solve goes on).
void dump_if_listed(const KktDumpSetup& setup, long number, int n, long nz, const int* irn, const int* icn,
                    const double* a);

// Reads a file written by write_kkt_dump; returns false with err naming the file and the problem.
bool read_kkt_dump(const std::string& path, KktMatrix& m, std::string& err);

}  // namespace nlsolve
