// A shared library without the Pliant entry point.
extern "C" int not_a_plugin() { return 42; }
