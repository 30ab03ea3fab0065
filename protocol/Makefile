# eeec protocol: native tests, cross-language tool, fuzzer, AVR compile check.
#   make -C protocol test                  doctest tests (g++ -Werror, ASan+UBSan) + AVR compile check
#   make -C protocol tool                  build/eeec_codec_tool (used by tests/protocol)
#   make -C protocol fuzz FUZZ_SECONDS=10  libFuzzer on FrameDecoder; corpus in build/fuzz-corpus, crash-* in build/
#                                          (FUZZ_JOBS=2 forks two workers for long runs)
#   make -C protocol check                 python3 generate.py --check
BUILD ?= build
CXX ?= g++
CLANGXX ?= clang++
AVRCXX ?= avr-g++
PYTHON ?= python3
FUZZ_SECONDS ?= 10
FUZZ_JOBS ?= 1

WARN := -Wall -Wextra -Werror -Wshadow -Wconversion -Wsign-conversion -pedantic
CXXFLAGS ?= -std=c++11 -O1 -g $(WARN)
SAN := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
INC := -Igenerated -Icpp

HEADERS := generated/eeec_protocol.h generated/golden_vectors.h generated/eeec_protocol_reflect.h \
           cpp/eeec_framing.h cpp/eeec_decoder.h
TEST_SRC := native/main.cpp native/test_framing.cpp native/test_codec.cpp

.PHONY: all test tool fuzz fuzz-build avr-check check clean
all: test tool

$(BUILD):
	mkdir -p $(BUILD)

$(BUILD)/native_tests: $(TEST_SRC) $(HEADERS) | $(BUILD)
	$(CXX) $(CXXFLAGS) $(SAN) $(INC) $(TEST_SRC) -o $@

$(BUILD)/eeec_codec_tool: native/codec_tool.cpp $(HEADERS) | $(BUILD)
	$(CXX) -std=c++11 -O2 -Wall -Wextra -Werror $(INC) $< -o $@

$(BUILD)/fuzz_decoder: native/fuzz_decoder.cpp $(HEADERS) | $(BUILD)
	$(CLANGXX) -std=c++11 -O1 -g -Wall -Wextra -Werror -fsanitize=fuzzer,address,undefined \
	  -fno-sanitize-recover=all $(INC) $< -o $@

# The header must stay valid C++11 for the ATmega2560 with avr-gcc 5.4 (no STL there).
$(BUILD)/avr_check.o: native/avr_check.cpp $(HEADERS) | $(BUILD)
	$(AVRCXX) -std=c++11 -mmcu=atmega2560 -DF_CPU=16000000L -Os $(WARN) -Igenerated -c $< -o $@

avr-check: $(BUILD)/avr_check.o

test: $(BUILD)/native_tests avr-check
	$(BUILD)/native_tests

tool: $(BUILD)/eeec_codec_tool

fuzz-build: $(BUILD)/fuzz_decoder $(BUILD)/eeec_codec_tool

fuzz: fuzz-build
	mkdir -p $(BUILD)/fuzz-corpus
	$(BUILD)/eeec_codec_tool seed $(BUILD)/fuzz-corpus
	cd $(BUILD) && ./fuzz_decoder -max_total_time=$(FUZZ_SECONDS) -max_len=512 -print_final_stats=1 \
	  -artifact_prefix=./ $(if $(filter-out 1,$(FUZZ_JOBS)),-fork=$(FUZZ_JOBS)) fuzz-corpus

check:
	$(PYTHON) generate.py --check

clean:
	rm -rf $(BUILD)
