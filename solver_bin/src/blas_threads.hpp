// blas_threads.hpp - the dense kernels ldlt calls, and a BLAS that two threads may call at once.
//
// Debian's OpenBLAS comes as a serial build and a pthread build (libopenblas0-serial,
// libopenblas0-pthread).  The serial one, the system's libblas.so.3 here (setup.sh), takes no
// locks: two threads calling it at once can share its work buffers and compute wrong results.
// The pthread build is safe to call from several threads; as the system BLAS it would also start
// threads of its own in every process at load time (and under an address-space limit, hang while
// doing so).  So the driver opens the pthread build privately, with threads of its own set to
// one, only when ldlt is asked for two threads.
#pragma once
#include <cblas.h>

namespace nlsolve {

struct DenseKernels {
  decltype(&cblas_dgemm) dgemm;
  decltype(&cblas_dtrsm) dtrsm;
  decltype(&cblas_dtrsv) dtrsv;
  decltype(&cblas_dgemv) dgemv;
};

// The process's BLAS.
const DenseKernels& process_blas();

// Kernels two threads may call at once: the process's BLAS when it is not OpenBLAS's serial
// build, else OpenBLAS's pthread build, opened once with its own symbols bound to itself and
// running each call on the calling thread; nullptr when neither is at hand.
const DenseKernels* thread_safe_blas();

}  // namespace nlsolve
