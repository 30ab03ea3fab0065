"""Arduino framework of the avr-debian platform: Debian's arduino-core-avr.

The core and the board's variant come from /usr/share/arduino/hardware/arduino/avr
(or $EEEC_ARDUINO_AVR_DIR). As in firmware/Makefile, the core is compiled into an
archive with -w and -fpermissive (its own code, not ours) and without WString.cpp,
which gcc-avr 5.4 cannot compile (String is never used by the sketches).
"""
import os
import sys

from SCons.Script import DefaultEnvironment

env = DefaultEnvironment()
board = env.BoardConfig()

ARDUINO_DIR = os.environ.get("EEEC_ARDUINO_AVR_DIR", "/usr/share/arduino/hardware/arduino/avr")
CORE_DIR = os.path.join(ARDUINO_DIR, "cores", board.get("build.core", "arduino"))
VARIANT_DIR = os.path.join(ARDUINO_DIR, "variants", board.get("build.variant"))
CORE_LEFT_OUT = ["WString.cpp"]

for path in (CORE_DIR, VARIANT_DIR):
    if not os.path.isdir(path):
        sys.stderr.write("avr-debian: no Arduino core at %s (install Debian's arduino-core-avr, "
                         "or set EEEC_ARDUINO_AVR_DIR)\n" % path)
        env.Exit(1)

env.Append(
    CPPDEFINES=["ARDUINO_ARCH_AVR", ("ARDUINO", 10808)],
    CPPPATH=[CORE_DIR, VARIANT_DIR],
)

core_env = env.Clone()
core_env.Append(CCFLAGS=["-w"], CXXFLAGS=["-fpermissive"])
core_filter = ["+<*>"] + ["-<%s>" % name for name in CORE_LEFT_OUT]
libs = [core_env.BuildLibrary(os.path.join("$BUILD_DIR", "FrameworkArduino"), CORE_DIR, core_filter)]
if any(name.endswith((".c", ".cpp", ".S")) for name in os.listdir(VARIANT_DIR)):
    libs.append(core_env.BuildLibrary(os.path.join("$BUILD_DIR", "FrameworkArduinoVariant"), VARIANT_DIR))
env.Prepend(LIBS=libs)
