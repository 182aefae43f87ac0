#include "commands.hpp"
namespace eriface { int runSynth(const SynthOptions&) { return 1; } }
