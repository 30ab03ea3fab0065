"""Build script of the native-local platform: the host's gcc/g++ from PATH.

Like PlatformIO's own native platform it adds no flags of its own: platformio.ini's
build_flags are the whole command line. `pio test` runs the program it builds.
"""
from SCons.Script import AlwaysBuild, Default, DefaultEnvironment

env = DefaultEnvironment()
env.Replace(
    AR="ar",
    AS="gcc",
    CC="gcc",
    CXX="g++",
    LINK="g++",
    RANLIB="ranlib",
)

program = env.BuildProgram()
AlwaysBuild(env.Alias("exec", program, env.VerboseAction("$SOURCE $PROGRAM_ARGS", "Executing $SOURCE")))
AlwaysBuild(env.Alias("upload", program, env.VerboseAction("$SOURCE $PROGRAM_ARGS", "Executing $SOURCE")))
Default([program])
