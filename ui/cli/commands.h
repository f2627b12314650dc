// The facesculpt subcommands. Each returns the process exit status and prints its own errors
// (one line on stderr).
#pragma once

namespace facesculpt::cli {

int run_corpus(int argc, char** argv);
int run_render(int argc, char** argv);
int run_build(int argc, char** argv);
int run_info(int argc, char** argv);
int run_bench(int argc, char** argv);
int run_eval(int argc, char** argv);
int run_sculpt(int argc, char** argv);

}  // namespace facesculpt::cli
