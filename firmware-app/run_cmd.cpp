#include "commands.hpp"
namespace eriface { int runRun(const RunOptions&) { return 1; } }
