// blas_threads.cpp - see blas_threads.hpp.
#include "blas_threads.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <string>

namespace nlsolve {

namespace {
// Debian's pthread build of OpenBLAS (libopenblas0-pthread).
constexpr const char* kPthreadOpenblas = "/usr/lib/x86_64-linux-gnu/openblas-pthread/libopenblas.so.0";

// OpenBLAS's serial build says so: openblas_get_parallel() is 0.
bool process_blas_is_serial_openblas() {
  using Parallel = int (*)();
  auto parallel = reinterpret_cast<Parallel>(dlsym(RTLD_DEFAULT, "openblas_get_parallel"));
  return parallel && parallel() == 0;
}

// The pthread build, loaded with OPENBLAS_NUM_THREADS=1 (read by its constructor, so that it
// starts no threads) and RTLD_DEEPBIND (its calls to its own entry points, such as its buffer
// allocator, stay inside it rather than reaching the serial build's); nullptr if it cannot be.
const DenseKernels* open_pthread_openblas() {
  static DenseKernels kernels;
  const char* before = std::getenv("OPENBLAS_NUM_THREADS");
  const std::string kept = before ? before : "";
  setenv("OPENBLAS_NUM_THREADS", "1", 1);
  void* library = dlopen(kPthreadOpenblas, RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
  if (before) setenv("OPENBLAS_NUM_THREADS", kept.c_str(), 1);
  else unsetenv("OPENBLAS_NUM_THREADS");
  if (!library) return nullptr;
  kernels.dgemm = reinterpret_cast<decltype(&cblas_dgemm)>(dlsym(library, "cblas_dgemm"));
  kernels.dtrsm = reinterpret_cast<decltype(&cblas_dtrsm)>(dlsym(library, "cblas_dtrsm"));
  kernels.dtrsv = reinterpret_cast<decltype(&cblas_dtrsv)>(dlsym(library, "cblas_dtrsv"));
  kernels.dgemv = reinterpret_cast<decltype(&cblas_dgemv)>(dlsym(library, "cblas_dgemv"));
  return kernels.dgemm && kernels.dtrsm && kernels.dtrsv && kernels.dgemv ? &kernels : nullptr;
}
}  // namespace

const DenseKernels& process_blas() {
  static const DenseKernels kernels{&cblas_dgemm, &cblas_dtrsm, &cblas_dtrsv, &cblas_dgemv};
  return kernels;
}

const DenseKernels* thread_safe_blas() {
  static const DenseKernels* kernels = process_blas_is_serial_openblas() ? open_pthread_openblas() : &process_blas();
  return kernels;
}

}  // namespace nlsolve
