#include <locus/common/threads.h>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace locus {

unsigned int
resolveThreads(unsigned int requested)
{
#ifdef _OPENMP
  return requested == 0 ? static_cast<unsigned int>(omp_get_num_procs()) : requested;
#else
  (void)requested;
  return 1;
#endif
}

} // namespace locus
