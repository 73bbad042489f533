/// \file threads.h
/// \brief The thread count every LOCUS class uses.
/// \ingroup common
#pragma once

#include <locus/common/export.h>

namespace locus {

/// \brief `requested`, or every core when it is 0 (1 without OpenMP).
LOCUS_EXPORTS unsigned int resolveThreads(unsigned int requested);

} // namespace locus
