// The subcommands of `fflight`; each returns the process's exit status.
#pragma once

namespace fflight::client {

int light_command(int argc, char** argv);   // fflight light
int verify_command(int argc, char** argv);  // fflight verify
int bench_command(int argc, char** argv);   // fflight bench
int health_command(int argc, char** argv);  // fflight health
int report_command(int argc, char** argv);  // fflight report

}  // namespace fflight::client
