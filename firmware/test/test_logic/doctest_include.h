// Debian's doctest-dev installs <doctest/doctest.h>; PlatformIO's doctest
// package puts doctest.h on the include path directly.
#if defined(__has_include)
#if __has_include(<doctest/doctest.h>)
#include <doctest/doctest.h>
#else
#include <doctest.h>
#endif
#else
#include <doctest/doctest.h>
#endif
