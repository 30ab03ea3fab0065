# CI build of both firmwares with Debian's gcc-avr + arduino-core-avr, with
# the flags PlatformIO's atmelavr/arduino build uses for a megaatmega2560
# (see platformio.ini: same sources, same defines).
#
#   make -C firmware              build/thalamus.elf|.hex, build/motor.elf|.hex
#                                 (prints avr-size; fails over the budgets)
#   make -C firmware test         native doctest suite of lib/eeec_logic (g++ -Werror)
#   make -C firmware native-lib   build/native/libeeec_fw_logic.so (C API for ctypes)
#   make -C firmware fuses PROGRAMMER=usbasp [PORT=/dev/ttyACM0] [ISP_BAUD=19200] [PRINT=1]
#                                 brown-out detection at 4.3 V (extended fuse), through
#                                 an ISP programmer; PRINT=1 only prints the avrdude line
#   make -C firmware clean
#
# Incremental (-MMD dependencies) and parallel-safe (every rule creates its
# own directory; outputs are written under a temporary name and renamed).

HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
BUILD := $(HERE)/build
ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR := $(ARDUINO_DIR)/cores/arduino
VARIANT_DIR := $(ARDUINO_DIR)/variants/mega
PROTO_DIR := $(abspath $(HERE)/../protocol/generated)

# Budgets (ATmega2560: 256 KiB flash, 8 KiB SRAM; ours are deliberately tight)
FLASH_BUDGET ?= 32768
RAM_BUDGET ?= 2048

AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_AR := avr-gcc-ar
AVR_OBJCOPY := avr-objcopy
AVR_SIZE := avr-size
CXX ?= g++
HOST_CXX := $(CXX)

# ---- flags (mirror platformio.ini)
MCU_FLAGS := -mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO=10808 -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR
# 128-byte TX ring: the longest frame (LinkCounters, ~66 bytes on the wire)
# must fit so that replies never wait on their own size
BOARD_DEFS := -DSERIAL_TX_BUFFER_SIZE=128
OPT := -Os -g -ffunction-sections -fdata-sections
CORE_CFLAGS := $(MCU_FLAGS) $(BOARD_DEFS) $(OPT) -std=gnu11 -w
CORE_CXXFLAGS := $(MCU_FLAGS) $(BOARD_DEFS) $(OPT) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics -fpermissive -w
CORE_ASFLAGS := $(MCU_FLAGS) -x assembler-with-cpp
CORE_INC := -I$(CORE_DIR) -I$(VARIANT_DIR)
OWN_WARN := -Wall -Wextra -Werror
OWN_INC := -I$(HERE)/lib/eeec_logic/src -I$(HERE)/lib/eeec_board/src -I$(PROTO_DIR) $(CORE_INC)
OWN_CXXFLAGS := $(MCU_FLAGS) $(BOARD_DEFS) $(OPT) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics $(OWN_WARN)
LDFLAGS := -mmcu=atmega2560 -Os -Wl,--gc-sections
DEPFLAGS = -MMD -MP -MF $(@:.o=.d)

# git commit of the build, for Identify.build_id (0 outside a git checkout)
BUILD_ID := $(shell git -C $(HERE) rev-parse --short=8 HEAD 2>/dev/null | grep -E '^[0-9a-f]{8}$$' || echo 0)
ifeq ($(BUILD_ID),0)
BUILD_ID_DEF := 0
else
BUILD_ID_DEF := 0x$(BUILD_ID)UL
endif
# a stamp that changes only when the commit does, so that only board_core.o rebuilds
BUILD_ID_STAMP := $(BUILD)/build_id.stamp
$(shell mkdir -p $(BUILD) && (echo $(BUILD_ID_DEF) | cmp -s - $(BUILD_ID_STAMP) || echo $(BUILD_ID_DEF) > $(BUILD_ID_STAMP)))

# ---- sources
# WString.cpp does not compile with gcc-avr 5.4 (and String is never used);
# the USB files compile to nothing on the Mega but cost nothing to leave out.
CORE_EXCLUDE := WString.cpp CDC.cpp PluggableUSB.cpp USBCore.cpp
CORE_C := $(wildcard $(CORE_DIR)/*.c)
CORE_CPP := $(filter-out $(addprefix $(CORE_DIR)/,$(CORE_EXCLUDE)),$(wildcard $(CORE_DIR)/*.cpp))
CORE_S := $(wildcard $(CORE_DIR)/*.S)
CORE_OBJ := $(patsubst $(CORE_DIR)/%,$(BUILD)/avr/core/%.o,$(CORE_C) $(CORE_CPP) $(CORE_S))

LOGIC_SRC := $(wildcard $(HERE)/lib/eeec_logic/src/*.cpp)
BOARD_SRC := $(wildcard $(HERE)/lib/eeec_board/src/*.cpp)
LIB_OBJ := $(patsubst $(HERE)/%.cpp,$(BUILD)/avr/%.o,$(LOGIC_SRC) $(BOARD_SRC))
BOARDS := thalamus motor
sketch_obj = $(patsubst $(HERE)/%.cpp,$(BUILD)/avr/%.o,$(wildcard $(HERE)/$(1)/*.cpp))

ELVES := $(foreach b,$(BOARDS),$(BUILD)/$(b).elf)
HEXES := $(ELVES:.elf=.hex)

.PHONY: all size test native-lib clean fuses
.DEFAULT_GOAL := all

all: $(ELVES) $(HEXES)
	@$(AVR_SIZE) $(ELVES)
	@for e in $(ELVES); do $(HERE)/tools/check_size.sh $$e $(FLASH_BUDGET) $(RAM_BUDGET) report; done

size: all

# ---- AVR compile rules
$(BUILD)/avr/core/%.c.o: $(CORE_DIR)/%.c
	@mkdir -p $(@D)
	$(AVR_CC) $(CORE_CFLAGS) $(CORE_INC) $(DEPFLAGS) -c $< -o $@

$(BUILD)/avr/core/%.cpp.o: $(CORE_DIR)/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(CORE_CXXFLAGS) $(CORE_INC) $(DEPFLAGS) -c $< -o $@

$(BUILD)/avr/core/%.S.o: $(CORE_DIR)/%.S
	@mkdir -p $(@D)
	$(AVR_CC) $(CORE_ASFLAGS) $(CORE_INC) $(DEPFLAGS) -c $< -o $@

# an archive, as the Arduino IDE does: unused core objects (and their ISRs) stay out
$(BUILD)/avr/libcore.a: $(CORE_OBJ)
	@mkdir -p $(@D)
	@rm -f $@.tmp
	$(AVR_AR) rcs $@.tmp $^
	@mv -f $@.tmp $@

$(BUILD)/avr/lib/eeec_board/src/board_core.o: $(BUILD_ID_STAMP)
$(BUILD)/avr/lib/eeec_board/src/board_core.o: OWN_CXXFLAGS += -DEEEC_BUILD_ID=$(BUILD_ID_DEF)

$(BUILD)/avr/lib/%.o: $(HERE)/lib/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(OWN_CXXFLAGS) $(OWN_INC) $(DEPFLAGS) -c $< -o $@

# each sketch sees its own pins.h first
$(BUILD)/avr/thalamus/%.o: $(HERE)/thalamus/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(OWN_CXXFLAGS) -I$(HERE)/thalamus $(OWN_INC) $(DEPFLAGS) -c $< -o $@

$(BUILD)/avr/motor/%.o: $(HERE)/motor/%.cpp
	@mkdir -p $(@D)
	$(AVR_CXX) $(OWN_CXXFLAGS) -I$(HERE)/motor $(OWN_INC) $(DEPFLAGS) -c $< -o $@

# link to a temporary name, check the budgets, then publish: an ELF that
# exists has passed the budget check
define elf_rule
$(BUILD)/$(1).elf: $(call sketch_obj,$(1)) $(LIB_OBJ) $(BUILD)/avr/libcore.a $(HERE)/tools/check_size.sh
	@mkdir -p $$(@D)
	$(AVR_CXX) $(LDFLAGS) -o $$@.tmp $(call sketch_obj,$(1)) $(LIB_OBJ) $(BUILD)/avr/libcore.a -lm
	@$(HERE)/tools/check_size.sh $$@.tmp $(FLASH_BUDGET) $(RAM_BUDGET) || { rm -f $$@.tmp $$@; exit 1; }
	@mv -f $$@.tmp $$@
endef
$(foreach b,$(BOARDS),$(eval $(call elf_rule,$(b))))

$(BUILD)/%.hex: $(BUILD)/%.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@.tmp
	@mv -f $@.tmp $@

# ---- native: doctest suite and the C API library
NATIVE := $(BUILD)/native
NATIVE_WARN := -Wall -Wextra -Werror -Wshadow
NATIVE_INC := -I$(HERE)/lib/eeec_logic/src -I$(HERE)/lib/eeec_logic -I$(PROTO_DIR)
# the tests also run under the sanitizers: an out-of-bounds read is a failure
TEST_CXXFLAGS := -std=c++11 -O1 -g $(NATIVE_WARN) -fsanitize=address,undefined -fno-sanitize-recover=all
# only the EEEC_API functions are exported
LIB_CXXFLAGS := -std=c++11 -O2 -g $(NATIVE_WARN) -fPIC -fvisibility=hidden
CAPI_SRC := $(HERE)/lib/eeec_logic/capi/eeec_logic_capi.cpp
TEST_SRC := $(wildcard $(HERE)/test/test_logic/*.cpp)
TEST_OBJ := $(patsubst $(HERE)/%.cpp,$(NATIVE)/test/%.o,$(LOGIC_SRC) $(CAPI_SRC) $(TEST_SRC))
SO_OBJ := $(patsubst $(HERE)/%.cpp,$(NATIVE)/pic/%.o,$(LOGIC_SRC) $(CAPI_SRC))

$(NATIVE)/test/%.o: $(HERE)/%.cpp
	@mkdir -p $(@D)
	$(HOST_CXX) $(TEST_CXXFLAGS) $(NATIVE_INC) $(DEPFLAGS) -c $< -o $@

$(NATIVE)/pic/%.o: $(HERE)/%.cpp
	@mkdir -p $(@D)
	$(HOST_CXX) $(LIB_CXXFLAGS) $(NATIVE_INC) $(DEPFLAGS) -c $< -o $@

$(NATIVE)/test_logic: $(TEST_OBJ)
	@mkdir -p $(@D)
	$(HOST_CXX) $(TEST_CXXFLAGS) -o $@.tmp $^
	@mv -f $@.tmp $@

$(NATIVE)/libeeec_fw_logic.so: $(SO_OBJ)
	@mkdir -p $(@D)
	$(HOST_CXX) -shared -o $@.tmp $^
	@mv -f $@.tmp $@

test: $(NATIVE)/test_logic
	$(NATIVE)/test_logic

native-lib: $(NATIVE)/libeeec_fw_logic.so

clean:
	rm -rf $(BUILD)

# ---- brown-out detection at 4.3 V (both boards; firmware/README.md, "Brown-out")
# ATmega2560 extended fuse: bits 7..3 unused (1), BODLEVEL2..0 in bits 2..0:
# 111 off, 110 1.8 V, 101 2.7 V (the Mega's stock 0xFD), 100 4.3 V (typ.; datasheet
# table "BODLEVEL Fuse Coding"). 16 MHz needs 4.5-5.5 V (the speed grades), so below
# 4.3 V the chip is held in reset instead of running out of spec. The low and high
# fuses stay as the Mega ships them. Fuses are written only through ISP (or high-voltage)
# programming: the stk500v2 boot loader cannot, so PROGRAMMER names an ISP programmer
# (usbasp, avrispmkII, stk500v1 = an Arduino as ISP with PORT and ISP_BAUD=19200, ...).
EFUSE_BOD_4V3 := 0xFC
PORT ?=
ISP_BAUD ?=
AVRDUDE ?= avrdude
FUSES_CMD = $(AVRDUDE) -c $(PROGRAMMER) -p atmega2560$(if $(PORT), -P $(PORT))$(if $(ISP_BAUD), -b $(ISP_BAUD)) -U efuse:w:$(EFUSE_BOD_4V3):m

fuses:
ifeq ($(strip $(PROGRAMMER)),)
	@echo "make fuses: PROGRAMMER is not set: name your ISP programmer (e.g. PROGRAMMER=usbasp;" \
	      "the boot loader cannot write fuses). The line it would run:" >&2
	@echo "$(AVRDUDE) -c <programmer> -p atmega2560 -U efuse:w:$(EFUSE_BOD_4V3):m" >&2
	@exit 2
else ifeq ($(PRINT),1)
	@echo "$(FUSES_CMD)"
else
	$(FUSES_CMD)
endif

-include $(shell find $(BUILD) -name '*.d' 2>/dev/null)
