// The plugin's one entry point: name, version, description; the API version is added by the
// macro, and the host checks it before anything is registered.
#include "pliant/core/plugin.h"

PLIANT_PLUGIN("example", "1.0.0", "Example plugin: a damped harmonic oscillator component");
