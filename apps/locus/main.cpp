// locus: the LOCUS command-line tool. Each subcommand runs one stage's class
// on files; see README.md.
#include "app.h"

#include <locus/version.h>

#include <cstdio>
#include <exception>

int
main(int argc, char** argv)
{
  locus::app::installSignalHandling(); // before any thread starts
  CLI::App root{
      "locus: robust curvature, outlier removal, denoising, lines of "
      "curvature and quad-dominant meshes on point clouds (LOCUS " LOCUS_VERSION_STRING
      ")"};
  root.set_version_flag("--version", LOCUS_VERSION_STRING);
  root.require_subcommand(1);
  root.fallthrough(false);
  locus::app::Action action;
  locus::app::registerInfo(root, action);
  locus::app::registerSynth(root, action);
  locus::app::registerEval(root, action);
  locus::app::registerNormals(root, action);
  locus::app::registerCurvature(root, action);
  locus::app::registerOutliers(root, action);
  locus::app::registerDenoise(root, action);
  locus::app::registerDirections(root, action);
  locus::app::registerLines(root, action);
  locus::app::registerMesh(root, action);
  locus::app::registerRun(root, action);
  locus::app::registerRender(root, action);
  locus::app::registerTile(root, action);
  locus::app::registerMerge(root, action);
  try {
    root.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return root.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return root.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "locus: error: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    if (action)
      action();
  } catch (const std::exception& e) {
    if (locus::app::cancelRequested()) { // whatever the stopped stage reported
      if (locus::app::claimCancelMessage())
        std::fprintf(stderr,
                     "locus: error: cancelled (signal %d)\n",
                     locus::app::cancelSignal());
      return 128 + locus::app::cancelSignal();
    }
    const bool usage = dynamic_cast<const locus::app::UsageError*>(&e) != nullptr;
    std::fprintf(
        stderr, "locus: error: %s%s\n", e.what(), usage ? " (see --help)" : "");
    return usage ? 2 : 1;
  }
  return 0;
}
