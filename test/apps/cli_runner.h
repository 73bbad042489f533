// Runs the locus tool as a user would and captures what it prints.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

struct CliResult
{
  int code{-1};
  std::string out;
  std::string err;
};

inline std::string
slurp(const std::string& path)
{
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// A fresh, empty scratch folder `locus_cli_<prefix>_<name>` under the temp dir.
inline std::filesystem::path
scratchDir(const std::string& prefix, const std::string& name)
{
  const auto dir =
      std::filesystem::temp_directory_path() / ("locus_cli_" + prefix + "_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

/// Runs a shell command line with stdin closed and captures its output.
inline CliResult
runCommand(const std::string& command_line)
{
  static int counter = 0;
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tag = std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::string out = (dir / ("locus_cli_out_" + tag)).string();
  const std::string err = (dir / ("locus_cli_err_" + tag)).string();
  const std::string cmd =
      "{ " + command_line + "; } </dev/null >'" + out + "' 2>'" + err + "'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

/// Runs `LOCUS_TOOL args` through the shell with stdin closed.
inline CliResult
runLocus(const std::string& args)
{
  return runCommand(std::string("'") + LOCUS_TOOL + "' " + args);
}

/// Number of lines of a text.
inline int
lineCount(const std::string& s)
{
  int n = 0;
  for (char c : s)
    n += c == '\n';
  return n;
}
