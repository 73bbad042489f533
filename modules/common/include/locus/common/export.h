/// \file export.h
/// \brief Symbol-visibility macros of the LOCUS libraries.
#pragma once

#if defined(_WIN32) && defined(LOCUS_SHARED_LIBS)
#ifdef LOCUS_BUILDING_LIBRARY
#define LOCUS_EXPORTS __declspec(dllexport)
#else
#define LOCUS_EXPORTS __declspec(dllimport)
#endif
#elif defined(__GNUC__) || defined(__clang__)
#define LOCUS_EXPORTS __attribute__((visibility("default")))
#else
#define LOCUS_EXPORTS
#endif
