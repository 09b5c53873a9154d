#pragma once
// The command line: `facet run|info|convert|job-types|version`. Each verb is sugar for a job
// document run through the job registry. Exit status: 0 done, 2 bad usage or bad input
// (one line on stderr), 1 internal error, 130 cancelled by Ctrl-C.

namespace facet::cli {

int main(int argc, char** argv);
//! `facet serve`: argv[1] is "serve". Throws InvalidInput on bad flags.
int serve_main(int argc, char** argv);

}  // namespace facet::cli
