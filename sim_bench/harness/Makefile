# eeec simavr harness.
#   make            -> build/eeec-avr  (links libsimavr 1.6 from Debian)
#   make testfw     -> build/testfw/{thalamus,motor}_test.elf: small Arduino
#                      sketches that exercise the harness without the firmware
#   make clean
# The pin maps come from the firmware (PINS_DIR/<board>/pins.h), so the harness
# and the firmware can never disagree about which pin is which.

HERE := $(dir $(abspath $(lastword $(MAKEFILE_LIST))))
PINS_DIR ?= $(abspath $(HERE)../../firmware)
BUILD := $(HERE)build

CC ?= cc
CFLAGS ?= -O2 -g
CFLAGS += -std=gnu11 -Wall -Wextra -MMD -MP
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr simavrparts 2>/dev/null || echo -I/usr/include/simavr -I/usr/include/simavr/parts)
CPPFLAGS += -I$(HERE) $(SIMAVR_CFLAGS) \
	-DTHALAMUS_PINS_H='"$(PINS_DIR)/thalamus/pins.h"' \
	-DMOTOR_PINS_H='"$(PINS_DIR)/motor/pins.h"'
LDLIBS := -lsimavrparts -lsimavr -lelf -lutil -lpthread -lm

SRCS := eeec_avr.c mega_pins.c board_thalamus.c board_motor.c
OBJS := $(SRCS:%.c=$(BUILD)/obj/%.o)

all: $(BUILD)/eeec-avr

$(BUILD)/eeec-avr: $(OBJS)
	$(CC) $(LDFLAGS) -o $@ $^ $(LDLIBS)

$(BUILD)/obj/%.o: $(HERE)%.c | $(BUILD)/obj
	$(CC) $(CPPFLAGS) $(CFLAGS) -c -o $@ $<

$(BUILD)/obj $(BUILD)/testfw/core:
	mkdir -p $@

# ---- test sketches (gcc-avr + Debian's Arduino core, as the firmware builds) ----
AVR_CORE := /usr/share/arduino/hardware/arduino/avr
AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_FLAGS := -mmcu=atmega2560 -DF_CPU=16000000L -DARDUINO_AVR_MEGA2560 -DARDUINO_ARCH_AVR \
	-DARDUINO=10800 -Os -g -ffunction-sections -fdata-sections \
	-I$(AVR_CORE)/cores/arduino -I$(AVR_CORE)/variants/mega
AVR_CXXFLAGS := $(AVR_FLAGS) -std=gnu++11 -fno-exceptions -fno-threadsafe-statics
# WString.cpp does not build with gcc-avr 5.4 (and String is never used)
CORE_SRCS := $(filter-out %/WString.cpp,$(wildcard $(AVR_CORE)/cores/arduino/*.c \
	$(AVR_CORE)/cores/arduino/*.cpp $(AVR_CORE)/cores/arduino/*.S))
CORE_OBJS := $(patsubst $(AVR_CORE)/cores/arduino/%,$(BUILD)/testfw/core/%.o,$(CORE_SRCS))
TESTFW := $(BUILD)/testfw/thalamus_test.elf $(BUILD)/testfw/motor_test.elf

testfw: $(TESTFW)

$(BUILD)/testfw/core/%.c.o: $(AVR_CORE)/cores/arduino/%.c | $(BUILD)/testfw/core
	$(AVR_CC) $(AVR_FLAGS) -std=gnu11 -c -o $@ $<
$(BUILD)/testfw/core/%.cpp.o: $(AVR_CORE)/cores/arduino/%.cpp | $(BUILD)/testfw/core
	$(AVR_CXX) $(AVR_CXXFLAGS) -c -o $@ $<
$(BUILD)/testfw/core/%.S.o: $(AVR_CORE)/cores/arduino/%.S | $(BUILD)/testfw/core
	$(AVR_CC) $(AVR_FLAGS) -x assembler-with-cpp -c -o $@ $<
$(BUILD)/testfw/core.a: $(CORE_OBJS)
	avr-ar rcs $@ $^

$(BUILD)/testfw/%_test.elf: $(HERE)testfw/%_test.cpp $(PINS_DIR)/%/pins.h $(BUILD)/testfw/core.a
	$(AVR_CXX) $(AVR_CXXFLAGS) -I$(PINS_DIR)/$* -Wl,--gc-sections -o $@ $< $(BUILD)/testfw/core.a -lm

clean:
	rm -rf $(BUILD)

.PHONY: all testfw clean
-include $(OBJS:.o=.d)
