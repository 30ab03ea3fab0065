"""Build script of the avr-debian platform: Debian's gcc-avr and binutils-avr from PATH.

PlatformIO runs this under SCons for each environment with `platform = avr-debian`.
The code-generation flags are those of firmware/Makefile (the CI build), so that both
builds of one sketch give the same firmware; tests/firmware/test_platformio.py checks it.
"""
from SCons.Script import AlwaysBuild, Builder, Default, DefaultEnvironment

env = DefaultEnvironment()
board = env.BoardConfig()
mcu = board.get("build.mcu")

env.Replace(
    AR="avr-gcc-ar",
    AS="avr-gcc",
    CC="avr-gcc",
    CXX="avr-g++",
    LINK="avr-g++",
    RANLIB="avr-gcc-ranlib",
    OBJCOPY="avr-objcopy",
    SIZETOOL="avr-size",
    ARFLAGS=["rc"],
    PROGNAME="firmware",
    PROGSUFFIX=".elf",
    # what `pio run` prints and checks against the board's upload.maximum_* sizes
    SIZEPROGREGEXP=r"^(?:\.text|\.data|\.bootloader)\s+(\d+).*",
    SIZEDATAREGEXP=r"^(?:\.data|\.bss|\.noinit)\s+(\d+).*",
    SIZEEEPROMREGEXP=r"^(?:\.eeprom)\s+(\d+).*",
    SIZECHECKCMD="$SIZETOOL -A -d $SOURCES",
    SIZEPRINTCMD="$SIZETOOL -A -d $SOURCES",
    UPLOADER="avrdude",
    UPLOADERFLAGS=[
        "-p", mcu,
        "-c", board.get("upload.protocol", "wiring"),
        "-b", "$UPLOAD_SPEED",
        "-P", '"$UPLOAD_PORT"',
        "-D",
    ],
    UPLOAD_SPEED=env.GetProjectOption("upload_speed", board.get("upload.speed", 115200)),
    UPLOADCMD="$UPLOADER $UPLOADERFLAGS -U flash:w:$SOURCES:i",
)

# firmware/Makefile: MCU_FLAGS, OPT and LDFLAGS (its own warnings come from platformio.ini)
env.Append(
    ASFLAGS=["-mmcu=%s" % mcu],
    ASPPFLAGS=["-x", "assembler-with-cpp"],
    CCFLAGS=["-mmcu=%s" % mcu, "-Os", "-g", "-ffunction-sections", "-fdata-sections"],
    CFLAGS=["-std=gnu11"],
    CXXFLAGS=["-std=gnu++11", "-fno-exceptions", "-fno-threadsafe-statics"],
    CPPDEFINES=[("F_CPU", "$BOARD_F_CPU")],
    LINKFLAGS=["-mmcu=%s" % mcu, "-Os", "-Wl,--gc-sections"],
    LIBS=["m"],
    BUILDERS=dict(
        ElfToHex=Builder(
            action=env.VerboseAction(
                "$OBJCOPY -O ihex -R .eeprom $SOURCES $TARGET", "Building $TARGET"),
            suffix=".hex",
        ),
    ),
)

elf = env.BuildProgram()
hex_file = env.ElfToHex("$BUILD_DIR/${PROGNAME}", elf)
env.Depends(hex_file, "checkprogsize")

AlwaysBuild(env.Alias("size", elf, env.VerboseAction("$SIZEPRINTCMD", "Calculating size $SOURCE")))

upload = env.Alias("upload", hex_file, env.VerboseAction(
    [env.VerboseAction(env.AutodetectUploadPort, "Looking for upload port..."), "$UPLOADCMD"],
    "Uploading $SOURCE"))
AlwaysBuild(upload)

Default([hex_file])
