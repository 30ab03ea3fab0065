// Test runner for `make -C firmware test` and `pio test -e native`.
#define DOCTEST_CONFIG_IMPLEMENT
#include "doctest_include.h"

int main(int argc, char** argv) {
    doctest::Context context;
#ifdef PIO_UNIT_TESTING
    // what PlatformIO's doctest runner expects to parse
    context.setOption("success", true);
    context.setOption("no-exitcode", true);
#endif
    context.applyCommandLine(argc, argv);
    return context.run();
}
