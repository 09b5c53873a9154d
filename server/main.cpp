// facet: flags and wiring only; the verbs live in server/cli/.
#include "server/cli/cli.h"

int main(int argc, char** argv) { return facet::cli::main(argc, argv); }
