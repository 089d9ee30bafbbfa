// kkt_dump.cpp - writing and reading KKT dumps (see kkt_dump.hpp).
#include "kkt_dump.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <unistd.h>

namespace nlsolve {

namespace {
constexpr char kMagic[9] = "KKTLT01\n";

template <class T>
void put(std::ofstream& os, const T& v) { os.write(reinterpret_cast<const char*>(&v), sizeof v); }
template <class T>
bool get(std::ifstream& is, T& v) { return static_cast<bool>(is.read(reinterpret_cast<char*>(&v), sizeof v)); }
}  // namespace

bool write_kkt_dump(const std::string& path, int n, int constraints, long factorization, long nz,
                    const int* irn, const int* icn, const double* a, std::string& err) {
  if (access(path.c_str(), F_OK) == 0) {
    err = path + " exists; it is kept";
    return false;
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream os(tmp, std::ios::binary | std::ios::trunc);
    if (!os) {
      err = "cannot write " + tmp + ": " + std::strerror(errno);
      return false;
    }
    os.write(kMagic, 8);
    put(os, static_cast<int32_t>(n));
    put(os, static_cast<int32_t>(constraints));
    put(os, static_cast<int64_t>(factorization));
    put(os, static_cast<int64_t>(nz));
    std::vector<int32_t> rows(nz), cols(nz);
    for (long k = 0; k < nz; ++k) {
      rows[k] = std::max(irn[k], icn[k]) - 1;
      cols[k] = std::min(irn[k], icn[k]) - 1;
    }
    os.write(reinterpret_cast<const char*>(rows.data()), nz * sizeof(int32_t));
    os.write(reinterpret_cast<const char*>(cols.data()), nz * sizeof(int32_t));
    os.write(reinterpret_cast<const char*>(a), nz * sizeof(double));
    if (!os.flush()) {
      err = "cannot write " + tmp + ": " + std::strerror(errno);
      std::remove(tmp.c_str());
      return false;
    }
  }
  // link() fails on an existing name, so two solves naming one file cannot replace each other's
  if (link(tmp.c_str(), path.c_str()) != 0) {
    err = (errno == EEXIST ? path + " exists; it is kept" : "cannot create " + path + ": " + std::strerror(errno));
    std::remove(tmp.c_str());
    return false;
  }
  std::remove(tmp.c_str());
  return true;
}

void dump_if_listed(const KktDumpSetup& setup, long number, int n, long nz, const int* irn, const int* icn,
                    const double* a) {
  if (setup.prefix.empty() || std::find(setup.at.begin(), setup.at.end(), number) == setup.at.end()) return;
  std::string err;
  const std::string path = setup.prefix + "-" + std::to_string(number) + ".kkt";
  if (!write_kkt_dump(path, n, setup.constraints, number, nz, irn, icn, a, err))
    std::fprintf(stderr, "ipopt: kkt_dump: %s\n", err.c_str());
}

bool read_kkt_dump(const std::string& path, KktMatrix& m, std::string& err) {
  std::ifstream is(path, std::ios::binary);
  if (!is) {
    err = path + ": " + std::strerror(errno);
    return false;
  }
  char magic[8];
  int32_t n = 0, constraints = 0;
  int64_t factorization = 0, nz = 0;
  if (!is.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0) {
    err = path + ": not a KKT dump (bad magic at byte 0)";
    return false;
  }
  if (!get(is, n) || !get(is, constraints) || !get(is, factorization) || !get(is, nz)) {
    err = path + ": truncated header";
    return false;
  }
  is.seekg(0, std::ios::end);
  const int64_t size = is.tellg();
  if (n < 1 || constraints < 0 || constraints > n || nz < 0 || size != 32 + nz * 16) {
    err = path + ": header (n " + std::to_string(n) + ", nz " + std::to_string(nz) + ") does not match the file size " +
          std::to_string(size);
    return false;
  }
  is.seekg(32);
  m.n = n;
  m.constraints = constraints;
  m.factorization = factorization;
  m.row.resize(nz);
  m.col.resize(nz);
  m.val.resize(nz);
  is.read(reinterpret_cast<char*>(m.row.data()), nz * sizeof(int32_t));
  is.read(reinterpret_cast<char*>(m.col.data()), nz * sizeof(int32_t));
  is.read(reinterpret_cast<char*>(m.val.data()), nz * sizeof(double));
  if (!is) {
    err = path + ": truncated entries";
    return false;
  }
  for (int64_t k = 0; k < nz; ++k)
    if (m.col[k] < 0 || m.row[k] < m.col[k] || m.row[k] >= n) {
      err = path + ": entry " + std::to_string(k) + " (" + std::to_string(m.row[k]) + ", " + std::to_string(m.col[k]) +
            ") is not in the lower triangle of an n = " + std::to_string(n) + " matrix";
      return false;
    }
  return true;
}

}  // namespace nlsolve
