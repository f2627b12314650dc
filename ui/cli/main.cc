// facesculpt: one program, one subcommand per job.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "commands.h"

namespace {

struct Subcommand {
  const char* name;
  const char* summary;
  int (*run)(int, char**);
};

const Subcommand kCommands[] = {
    {"corpus", "synthesize the open stand-in corpus (skin, skull, jaw, labels)", facesculpt::cli::run_corpus},
    {"render", "render corpus subjects (face and bones) to a PNG, without a GPU", facesculpt::cli::run_render},
    {"build", "build the anatomical local model from a corpus", facesculpt::cli::run_build},
    {"info", "print a model's figures", facesculpt::cli::run_info},
    {"bench", "time the ALM solve on the benchmark edits", facesculpt::cli::run_bench},
    {"sculpt", "apply a sculpt script; write the face and bones, a session, a report", facesculpt::cli::run_sculpt},
    {"eval", "reproduce held-out faces, beside baselines", facesculpt::cli::run_eval},
};

void usage(FILE* out) {
  std::fprintf(out,
               "usage: facesculpt SUBCOMMAND [OPTIONS]\n\n"
               "Interactive anatomical face sculpting (Gruber et al. 2020), command-line tools.\n\n"
               "subcommands:\n");
  for (const auto& c : kCommands) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
  std::fprintf(out, "\nfacesculpt SUBCOMMAND --help describes every option of a subcommand.\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : kCommands)
    if (!std::strcmp(argv[1], c.name)) {
      try {
        return c.run(argc, argv);
      } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "facesculpt %s: out of memory\n", c.name);
      } catch (const std::exception& e) { std::fprintf(stderr, "facesculpt %s: %s\n", c.name, e.what()); }
      return 1;
    }
  std::fprintf(stderr, "facesculpt: unknown subcommand '%s' (see facesculpt --help)\n", argv[1]);
  return 2;
}
