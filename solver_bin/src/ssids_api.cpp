// ssids_api.cpp - SSIDS opened at run time, and the AMD order handed to it (see ssids_api.hpp).
#include "ssids_api.hpp"

#include <dlfcn.h>

#include <algorithm>

#include <suitesparse/amd.h>

namespace nlsolve {

namespace {
template <class F>
bool find(void* library, const char* name, F& entry, std::string& err) {
  entry = reinterpret_cast<F>(dlsym(library, name));
  if (!entry) err = std::string("no ") + name + " in the SPRAL library";
  return entry != nullptr;
}
}  // namespace

bool load_ssids(const std::string& library, SsidsApi& api, std::string& err) {
  // global, so that the OpenMP runtime it brings is the one every later library sees
  void* handle = dlopen(library.c_str(), RTLD_NOW | RTLD_GLOBAL);
  if (!handle) {
    err = "cannot open " + library + ": " + dlerror();
    return false;
  }
  return find(handle, "spral_ssids_default_options", api.default_options, err) &&
         find(handle, "spral_ssids_analyse", api.analyse, err) && find(handle, "spral_ssids_factor", api.factor, err) &&
         find(handle, "spral_ssids_solve1", api.solve1, err) && find(handle, "spral_ssids_free", api.release, err);
}

std::vector<int> amd_positions(int n, const std::vector<int>& p, const std::vector<int>& i) {
  std::vector<int> degree(n, 0);
  for (int j = 0; j < n; ++j)
    for (int q = p[j]; q < p[j + 1]; ++q)
      if (i[q] != j) ++degree[j], ++degree[i[q]];
  std::vector<int> start(n + 1, 0), fill(n), adjacent;
  for (int j = 0; j < n; ++j) start[j + 1] = start[j] + degree[j];
  adjacent.resize(start[n]);
  std::copy(start.begin(), start.end() - 1, fill.begin());
  for (int j = 0; j < n; ++j)
    for (int q = p[j]; q < p[j + 1]; ++q)
      if (i[q] != j) adjacent[fill[j]++] = i[q], adjacent[fill[i[q]]++] = j;
  std::vector<int> perm(n), position(n);
  double control[AMD_CONTROL], info[AMD_INFO];
  amd_defaults(control);
  if (n > 0 && amd_order(n, start.data(), adjacent.data(), perm.data(), control, info) < AMD_OK)
    for (int k = 0; k < n; ++k) perm[k] = k;   // AMD fails only out of memory: the natural order then
  for (int k = 0; k < n; ++k) position[perm[k]] = k;
  return position;
}

}  // namespace nlsolve
