// fflight: the command-line client of fflightd.
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <string>

#include "command_line.hpp"
#include "commands.hpp"
#include "fflight/version.hpp"

namespace {

const char* usage =
    "fflight: the client of fflightd (OpenGL fixed-function lighting as a service)\n\n"
    "usage: fflight COMMAND [options]    (fflight COMMAND --help for its options)\n\n"
    "commands:\n"
    "  light   light a mesh file (OBJ, PLY, glTF) or the demo mesh; write PLY and PNG\n"
    "  verify  check a server against the local CPU reference on random scenes\n"
    "  bench   load-test one server or several (closed loop, open loop at a rate, or a rate sweep)\n"
    "  health  exit 0 when the server is ready\n"
    "  report  merge bench runs (their --json reports or --hdr-out logs) into one report\n"
    "\n"
    "  --version  print the version and exit\n"
    "\n"
    "Counts (--vertices, --jobs, --requests, ...) take the suffixes k, M and G: 2^10, 2^20, 2^30,\n"
    "as fflightd reads its sizes (--vertices 64k is 65536).\n"
    "\n"
    "Exit status: 0 on success (light wrote its files, verify found every answer right, bench\n"
    "measured jobs without errors, health found the server ready); 1 when the command failed (an\n"
    "error answer, a wrong color, a bench error or connection failure, a bench that measured nothing\n"
    "or whose open loop fell behind its rate, a server not ready, a file that cannot be read or\n"
    "written); 2 for a usage error (unknown command or option, a value refused), and for health\n"
    "when the server cannot be reached; 3 for a bench whose threshold failed (--max-p99, ...), or a\n"
    "bench --rate-sweep whose first step failed (no knee).\n";

}  // namespace

int main(int argc, char** argv) {
    using namespace fflight::client;
    if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0) {
        std::fputs(usage, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    const std::string command = argv[1];
    if (command == "--version") {
        std::cout << "fflight " << fflight::build_version << "\n";
        return 0;
    }
    try {
        if (command == "light") return light_command(argc, argv);
        if (command == "verify") return verify_command(argc, argv);
        if (command == "bench") return bench_command(argc, argv);
        if (command == "health") return health_command(argc, argv);
        if (command == "report") return report_command(argc, argv);
        std::cerr << "fflight: unknown command '" << command << "'\n\n" << usage;
        return 2;
    } catch (const usage_error& e) {
        std::cerr << "fflight " << e.what() << "\n";
        return 2;
    } catch (const std::bad_alloc&) {
        std::cerr << "fflight " << command << ": out of memory (std::bad_alloc)\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "fflight " << command << ": " << e.what() << "\n";
        return 1;
    }
}
