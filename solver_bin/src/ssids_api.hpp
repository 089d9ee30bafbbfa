// ssids_api.hpp - SPRAL SSIDS's C interface (spral_ssids.h), opened at run time, and the AMD
// order the driver hands it.
//
// The structures are declared here with the layout of spral_ssids.h (SPRAL 2025.09, the
// cmeel-spral wheel), so that the driver builds without SPRAL and loads it only when asked to.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace nlsolve {

struct SsidsOptions {
  int array_base, print_level, unit_diagnostics, unit_error, unit_warning, ordering, nemin;
  bool ignore_numa, use_gpu;
  int64_t min_gpu_work;
  float max_load_inbalance, gpu_perf_coeff;
  int scaling;
  int64_t small_subtree_threshold;
  int cpu_block_size;
  bool action;
  int pivot_method;
  double small, u;
  char unused[80];
};

struct SsidsInform {
  int flag, matrix_dup, matrix_missing_diag, matrix_outrange, matrix_rank, maxdepth, maxfront, num_delay;
  int64_t num_factor, num_flops;
  int num_neg, num_sup, num_two, stat, cuda_error, cublas_error, maxsupernode;
  char unused[76];
};

// The entry points used, from one dlopen of libspral.so.
struct SsidsApi {
  void (*default_options)(SsidsOptions*) = nullptr;
  void (*analyse)(bool check, int n, int* order, const int64_t* ptr, const int* row, const double* val, void** akeep,
                  const SsidsOptions*, SsidsInform*) = nullptr;
  void (*factor)(bool posdef, const int64_t* ptr, const int* row, const double* val, double* scale, void* akeep,
                 void** fkeep, const SsidsOptions*, SsidsInform*) = nullptr;
  void (*solve1)(int job, double* x, void* akeep, void* fkeep, const SsidsOptions*, SsidsInform*) = nullptr;
  int (*release)(void** akeep, void** fkeep) = nullptr;
};

// Opens library and finds the entry points; false with err naming the library or the symbol.
bool load_ssids(const std::string& library, SsidsApi& api, std::string& err);

// SuiteSparse AMD on the pattern of the lower triangle given by columns (p, i; 0-based), as the
// positions SSIDS takes (order[k]: the place of node k in the elimination).
std::vector<int> amd_positions(int n, const std::vector<int>& p, const std::vector<int>& i);

}  // namespace nlsolve
