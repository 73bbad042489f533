// Uses the installed LOCUS: reads a cloud, prints its size and spacing.
#include <locus/common/spacing.h>
#include <locus/io/cloud_io.h>
#include <locus/version.h>

#include <cstdio>

int
main(int argc, char** argv)
{
  if (argc != 2)
    return 2;
  locus::io::CloudData data;
  std::string error;
  if (!locus::io::readCloud(argv[1], data, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  std::printf("locus %s: %zu points, spacing %g\n",
              LOCUS_VERSION_STRING,
              data.cloud->size(),
              locus::meanSpacing(*data.cloud));
  return 0;
}
