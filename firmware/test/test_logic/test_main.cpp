// Test runner for `make -C firmware test` and `pio test -e native`.
#define DOCTEST_CONFIG_IMPLEMENT
#include "doctest_include.h"

#ifdef PIO_UNIT_TESTING
namespace {
// PlatformIO's doctest runner learns that a case passed only from the console reporter's
// --success output, and it collects each case's lines in a way that is quadratic in
// their number: the property tests print 360 000 lines for one case and `pio test`
// never ends. This reporter prints what the runner reads: every failure, and for each
// case its header with its first passing assertion.
struct PioReporter : doctest::ConsoleReporter {
    bool passed_logged = false;
    explicit PioReporter(const doctest::ContextOptions& co) : doctest::ConsoleReporter(co) {}
    void test_case_start(const doctest::TestCaseData& in) override {
        passed_logged = false;
        doctest::ConsoleReporter::test_case_start(in);
    }
    void log_assert(const doctest::AssertData& rb) override {
        if (!rb.m_failed) {
            if (passed_logged) return;
            passed_logged = true;
        }
        doctest::ConsoleReporter::log_assert(rb);
    }
};
}  // namespace
DOCTEST_REGISTER_REPORTER("pio", 1, PioReporter);
#endif

int main(int argc, char** argv) {
    doctest::Context context;
#ifdef PIO_UNIT_TESTING
    // what PlatformIO's doctest runner expects to parse
    context.setOption("success", true);
    context.setOption("no-exitcode", true);
    context.setOption("reporters", "pio");
#endif
    context.applyCommandLine(argc, argv);
    return context.run();
}
