# BRAVE firmware: both boards (Uno, Mega 2560) with Debian's gcc-avr/avr-libc/arduino-core-avr,
# the host-compiled protocol-core tests and fuzz harness, and the simavr harness.
#   make            build everything into build/
#   make check      build, run the host unit tests and bounded fuzz runs (the randomized
#                   harness always; libFuzzer too when a clang is installed)
#   make size       flash / RAM per board (avr-size)
ARDUINO_AVR ?= /usr/share/arduino/hardware/arduino/avr
CORE_DIR := $(ARDUINO_AVR)/cores/arduino
BUILD := build
FUZZ_RUNS ?= 200000

AVR_CC := avr-gcc
AVR_CXX := avr-g++
AVR_OBJCOPY := avr-objcopy
AVR_SIZE := avr-size
AVR_COMMON := -Os -g -ffunction-sections -fdata-sections -flto -DF_CPU=16000000L \
	-DARDUINO=10819 -DARDUINO_ARCH_AVR -DDECIMAL_DIG=__DECIMAL_DIG__ \
	-Icore -Ilibraries/BraveServo -I$(CORE_DIR)
AVR_WARN := -Wall -Wextra
AVR_CFLAGS := -std=gnu11
AVR_CXXFLAGS := -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics -Wno-error=narrowing
AVR_LDFLAGS := -Os -flto -fuse-linker-plugin -Wl,--gc-sections

uno_MCU := atmega328p
uno_DEFS := -DARDUINO_AVR_UNO -I$(ARDUINO_AVR)/variants/standard
mega_MCU := atmega2560
mega_DEFS := -DARDUINO_AVR_MEGA2560 -I$(ARDUINO_AVR)/variants/mega
BOARDS := uno mega

CORE_SRC := $(wildcard $(CORE_DIR)/*.c $(CORE_DIR)/*.cpp $(CORE_DIR)/*.S)
OWN_SRC := core/brave_proto.c core/brave_arm.c libraries/BraveServo/BraveServo.cpp brave_arm/brave_arm.ino

HOST_CC ?= gcc
HOST_CFLAGS := -std=c99 -O1 -g -Wall -Wextra -Werror -Icore -fsanitize=address,undefined -fno-omit-frame-pointer
# libFuzzer needs clang (Debian: clang-14 libclang-rt-14-dev); without it only the randomized harness
CLANG ?= $(firstword $(foreach c,clang clang-16 clang-15 clang-14,$(shell command -v $(c) 2>/dev/null)))
LIBFUZZER := $(if $(CLANG),$(BUILD)/host/fuzz_core_libfuzzer)
SIM_CFLAGS := -O2 -g -Wall -Wextra -I/usr/include/simavr
SIM_LIBS := -lsimavr -lutil -lpthread

.PHONY: all check size clean $(BOARDS)
all: $(BOARDS) $(BUILD)/host/test_core $(BUILD)/host/fuzz_core $(LIBFUZZER) $(BUILD)/sim/brave_simavr size

# ---------------------------------------------------------------- boards
define board_rules
$(1): $(BUILD)/$(1)/brave_arm.elf $(BUILD)/$(1)/brave_arm.hex
$(BUILD)/$(1)/core/%.c.o: $(CORE_DIR)/%.c
	@mkdir -p $$(@D)
	$(AVR_CC) -c -w -mmcu=$$($(1)_MCU) $(AVR_COMMON) $$($(1)_DEFS) $(AVR_CFLAGS) $$< -o $$@
$(BUILD)/$(1)/core/%.cpp.o: $(CORE_DIR)/%.cpp
	@mkdir -p $$(@D)
	$(AVR_CXX) -c -w -mmcu=$$($(1)_MCU) $(AVR_COMMON) $$($(1)_DEFS) $(AVR_CXXFLAGS) $$< -o $$@
$(BUILD)/$(1)/core/%.S.o: $(CORE_DIR)/%.S
	@mkdir -p $$(@D)
	$(AVR_CC) -c -mmcu=$$($(1)_MCU) -x assembler-with-cpp $(AVR_COMMON) $$($(1)_DEFS) $$< -o $$@
$(BUILD)/$(1)/own/%.c.o: %.c core/brave_proto.h core/brave_arm.h
	@mkdir -p $$(@D)
	$(AVR_CC) -c -mmcu=$$($(1)_MCU) $(AVR_COMMON) $(AVR_WARN) $$($(1)_DEFS) $(AVR_CFLAGS) $$< -o $$@
$(BUILD)/$(1)/own/%.cpp.o: %.cpp libraries/BraveServo/BraveServo.h
	@mkdir -p $$(@D)
	$(AVR_CXX) -c -mmcu=$$($(1)_MCU) $(AVR_COMMON) $(AVR_WARN) $$($(1)_DEFS) $(AVR_CXXFLAGS) $$< -o $$@
$(BUILD)/$(1)/own/%.ino.o: %.ino core/brave_arm.h libraries/BraveServo/BraveServo.h
	@mkdir -p $$(@D)
	$(AVR_CXX) -c -mmcu=$$($(1)_MCU) $(AVR_COMMON) $(AVR_WARN) $$($(1)_DEFS) $(AVR_CXXFLAGS) -x c++ $$< -o $$@
$(BUILD)/$(1)/core.a: $(patsubst $(CORE_DIR)/%,$(BUILD)/$(1)/core/%.o,$(CORE_SRC))
	rm -f $$@ && avr-gcc-ar rcs $$@ $$^
$(BUILD)/$(1)/brave_arm.elf: $(patsubst %,$(BUILD)/$(1)/own/%.o,$(OWN_SRC)) $(BUILD)/$(1)/core.a
	$(AVR_CC) -mmcu=$$($(1)_MCU) $(AVR_LDFLAGS) $$^ -lm -o $$@
$(BUILD)/$(1)/brave_arm.hex: $(BUILD)/$(1)/brave_arm.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $$< $$@
endef
$(foreach b,$(BOARDS),$(eval $(call board_rules,$(b))))

size: $(foreach b,$(BOARDS),$(BUILD)/$(b)/brave_arm.elf)
	@for b in $(BOARDS); do \
	  mcu=$$( [ $$b = uno ] && echo atmega328p || echo atmega2560 ); \
	  echo "== $$b ($$mcu)"; $(AVR_SIZE) -A $(BUILD)/$$b/brave_arm.elf | awk '/^\.text|^\.data|^\.bss/ {s[$$1]=$$2} END {printf "flash %d bytes (text %d + data %d), RAM %d bytes (data %d + bss %d)\n", s[".text"]+s[".data"], s[".text"], s[".data"], s[".data"]+s[".bss"], s[".data"], s[".bss"]}'; \
	done

# ---------------------------------------------------------------- host
$(BUILD)/host/test_core: host/test_core.c core/brave_proto.c core/brave_arm.c core/brave_proto.h core/brave_arm.h
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) host/test_core.c core/brave_proto.c core/brave_arm.c -o $@
$(BUILD)/host/fuzz_core: host/fuzz_core.c core/brave_proto.c core/brave_arm.c core/brave_proto.h core/brave_arm.h
	@mkdir -p $(@D)
	$(HOST_CC) $(HOST_CFLAGS) host/fuzz_core.c core/brave_proto.c core/brave_arm.c -o $@
$(BUILD)/host/fuzz_core_libfuzzer: host/fuzz_core.c core/brave_proto.c core/brave_arm.c core/brave_proto.h core/brave_arm.h
	@mkdir -p $(@D)
	$(CLANG) -std=c99 -O1 -g -Icore -DBRAVE_LIBFUZZER -fsanitize=fuzzer,address,undefined \
		host/fuzz_core.c core/brave_proto.c core/brave_arm.c -o $@
$(BUILD)/sim/brave_simavr: sim/brave_simavr.c
	@mkdir -p $(@D)
	$(HOST_CC) $(SIM_CFLAGS) $< -o $@ $(SIM_LIBS)

check: all
	$(BUILD)/host/test_core
	$(BUILD)/host/fuzz_core $(FUZZ_RUNS)
	$(if $(LIBFUZZER),mkdir -p $(BUILD)/fuzz && cd $(BUILD)/fuzz && ../host/fuzz_core_libfuzzer -runs=$(FUZZ_RUNS) -max_len=512)

clean:
	rm -rf $(BUILD)
