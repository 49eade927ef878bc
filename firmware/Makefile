# The rig bridge firmware: native unit tests, QEMU's STM32F405 board, the NUCLEO-F446RE board.
#
#   make -C firmware            all three: native, qemu-elf, nucleo (each ARM link prints flash and RAM use)
#   make -C firmware native     host gcc: build/native/test_core and test_can (when their sources exist),
#                               test_plant (the QEMU board's plant model: test_plant [total_ms [switch_ms [mA]]])
#   make -C firmware test       build the native binaries, run test_can and test_core's boot check
#   make -C firmware qemu-elf   build/qemu/bridge.elf (QEMU 7.2 netduinoplus2)
#   make -C firmware nucleo     build/nucleo/bridge.elf and bridge.bin (flash the .bin at 0x08000000)
#   make -C firmware qemu-bench build/qemu-bench/bench.elf: bench/*.c instead of core/main.c, for the
#                               emulated board (benchmarks/firmware_tick.py runs it)
#   make -s -C firmware qemu    start the emulated board; QEMU's first lines are
#                                 char device redirected to /dev/pts/N (label serial0)   <- host link (USART1)
#                                 char device redirected to /dev/pts/M (label serial1)   <- plant fixture (USART2)
#                               (builds the elf first if needed, silently; errors go to stderr; -s: see below)
#   make -C firmware clean
#
# V=1 shows the full commands. CFLAGS_EXTRA adds flags to every build, e.g.
# CFLAGS_EXTRA=-DSAS_CURRENT_LIMIT_MA=800. The ARM builds need arm-none-eabi-gcc with newlib (nano.specs),
# `qemu` needs qemu-system-arm; without them the build stops with the apt line that installs them.

MAKEFLAGS += --no-print-directory
.DEFAULT_GOAL := all
.DELETE_ON_ERROR:
.SUFFIXES:

BUILD := build
HOST_CC ?= gcc
ARM_PREFIX ?= arm-none-eabi-
ARM_CC := $(ARM_PREFIX)gcc
ARM_SIZE := $(ARM_PREFIX)size
ARM_OBJCOPY := $(ARM_PREFIX)objcopy
QEMU ?= qemu-system-arm
INSTALL_LINE := apt-get install --no-install-recommends gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm

ifeq ($(V),1)
Q :=
else
Q := @
endif

WARN := -std=c11 -Wall -Wextra -Werror

# ---- native -----------------------------------------------------------------------------------------
HOST_CFLAGS := $(WARN) -O2 $(CFLAGS_EXTRA)
CORE_LIB_SRCS := $(filter-out core/main.c,$(wildcard core/*.c))
CORE_HDRS := $(wildcard core/*.h)

TEST_CORE_SRCS := $(wildcard tests/test_core.c) $(CORE_LIB_SRCS) $(wildcard boards/native/hal_native.c)
TEST_CAN_SRCS := $(wildcard tests/test_can.c) $(wildcard can/*.c)
TEST_PLANT_SRCS := tests/test_plant.c boards/qemu_f405/plant.c

NATIVE_TESTS := $(if $(wildcard tests/test_core.c),$(BUILD)/native/test_core) \
                $(if $(wildcard tests/test_can.c),$(BUILD)/native/test_can)
NATIVE_BINS := $(NATIVE_TESTS) $(BUILD)/native/test_plant

.PHONY: all native test qemu-elf nucleo qemu qemu-bench clean arm-toolchain qemu-tool

all: native qemu-elf nucleo

native: $(NATIVE_BINS)

$(BUILD)/native/test_core: $(TEST_CORE_SRCS) $(CORE_HDRS) $(wildcard boards/native/*.h tests/*.h) Makefile
	@mkdir -p $(@D)
	@echo "  CC      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -Icore -Iboards/native -Itests -o $@ $(filter %.c,$^)

$(BUILD)/native/test_can: $(TEST_CAN_SRCS) $(wildcard can/*.h tests/*.h) $(CORE_HDRS) Makefile
	@mkdir -p $(@D)
	@echo "  CC      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -Ican -Icore -Itests -o $@ $(filter %.c,$^)

$(BUILD)/native/test_plant: $(TEST_PLANT_SRCS) boards/qemu_f405/plant.h Makefile
	@mkdir -p $(@D)
	@echo "  CC      $@"
	$(Q)$(HOST_CC) $(HOST_CFLAGS) -Iboards/qemu_f405 -o $@ $(filter %.c,$^)

# test_can checks itself; test_core is a driver that pytest feeds from the host's codec
# (python -m pytest tests/firmware), so here it only has to start and say the boot state.
test: $(NATIVE_BINS)
	@echo "  RUN     $(BUILD)/native/test_can"; ./$(BUILD)/native/test_can
	@echo "  RUN     $(BUILD)/native/test_core (boot state)"; echo state | ./$(BUILD)/native/test_core | \
	  grep -q "^state applied=0 enabled=0" || { echo "test_core: not at 0 A with the output off at boot" >&2; exit 1; }
	@echo "  the core's full tests: python -m pytest tests/firmware"

# ---- ARM (both STM32F4 boards) ------------------------------------------------------------------------
ARM_ARCH := -mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16
ARM_CFLAGS := $(WARN) $(ARM_ARCH) -O2 -g -ffreestanding -ffunction-sections -fdata-sections \
              -Icore -Iboards/stm32f4 $(CFLAGS_EXTRA)
ARM_LDFLAGS := $(ARM_ARCH) -nostartfiles --specs=nano.specs -Wl,--gc-sections -Lboards/stm32f4
# The portable core (main.c included); overridable, e.g. with a probe main for board bring-up.
ARM_CORE_SRCS ?= $(wildcard core/*.c)
STM32F4_SRCS := $(wildcard boards/stm32f4/*.c)
STM32F4_DEPS := $(wildcard boards/stm32f4/*.h boards/stm32f4/*.ld)

QEMU_ELF := $(BUILD)/qemu/bridge.elf
QEMU_SRCS := $(ARM_CORE_SRCS) $(STM32F4_SRCS) $(wildcard boards/qemu_f405/*.c)
NUCLEO_ELF := $(BUILD)/nucleo/bridge.elf
NUCLEO_BIN := $(BUILD)/nucleo/bridge.bin
NUCLEO_SRCS := $(ARM_CORE_SRCS) $(STM32F4_SRCS) $(wildcard boards/nucleo_f446/*.c)

# $(call arm_link,board name,board dir,linker script)
define arm_link
	@mkdir -p $(@D)
	$(if $(QUIET),,@echo "  CC/LD   $@")
	$(Q)$(ARM_CC) $(ARM_CFLAGS) -I$(2) $(ARM_LDFLAGS) -T$(3) -Wl,-Map=$(@:.elf=.map) -o $@ $(filter %.c,$^)
	$(if $(QUIET),,@$(ARM_SIZE) $@ | awk 'NR == 2 { printf "$(1): flash %d B, RAM %d B (stack included)\n", $$1 + $$2, $$2 + $$3 }')
endef

qemu-elf: $(QEMU_ELF)

$(QEMU_ELF): $(QEMU_SRCS) $(CORE_HDRS) $(STM32F4_DEPS) $(wildcard boards/qemu_f405/*.h boards/qemu_f405/*.ld) \
             Makefile | arm-toolchain
	$(call arm_link,qemu_f405,boards/qemu_f405,boards/qemu_f405/stm32f405.ld)

nucleo: $(NUCLEO_ELF) $(NUCLEO_BIN)

$(NUCLEO_ELF): $(NUCLEO_SRCS) $(CORE_HDRS) $(STM32F4_DEPS) \
               $(wildcard boards/nucleo_f446/*.h boards/nucleo_f446/*.ld) Makefile | arm-toolchain
	$(call arm_link,nucleo_f446,boards/nucleo_f446,boards/nucleo_f446/stm32f446re.ld)

BENCH_ELF := $(BUILD)/qemu-bench/bench.elf
BENCH_SRCS := $(wildcard bench/*.c) $(CORE_LIB_SRCS) $(STM32F4_SRCS) $(wildcard boards/qemu_f405/*.c)

qemu-bench: $(BENCH_ELF)

$(BENCH_ELF): $(BENCH_SRCS) $(CORE_HDRS) $(STM32F4_DEPS) $(wildcard boards/qemu_f405/*.h boards/qemu_f405/*.ld) \
              Makefile | arm-toolchain
	$(call arm_link,qemu_f405 bench,boards/qemu_f405,boards/qemu_f405/stm32f405.ld)

$(NUCLEO_BIN): $(NUCLEO_ELF)
	$(Q)$(ARM_OBJCOPY) -O binary $< $@

arm-toolchain:
	@command -v $(ARM_CC) >/dev/null 2>&1 || { echo "firmware: $(ARM_CC) not found; install the toolchain with:" \
	  "$(INSTALL_LINE)" >&2; exit 1; }
	@test -f "$$($(ARM_CC) -print-file-name=nano.specs)" || { echo "firmware: newlib (nano.specs) not found for" \
	  "$(ARM_CC); install it with: $(INSTALL_LINE)" >&2; exit 1; }

qemu-tool:
	@command -v $(QEMU) >/dev/null 2>&1 || { echo "firmware: $(QEMU) not found; install it with:" \
	  "$(INSTALL_LINE)" >&2; exit 1; }

# Nothing on stdout before QEMU's own lines: the build runs quietly with its output on stderr (QEMU 7.2
# flushes its port lines at once, also into a pipe). But GNU make itself prints "make: Entering
# directory ..." when started with -C, before any recipe runs, and a makefile cannot turn that off (make
# 4.3 ignores --no-print-directory set here for its own top level): use `make -s -C firmware qemu`,
# `make --no-print-directory -C firmware qemu` or `cd firmware && make qemu` for QEMU's line to be first.
# QEMU runs at real-time priority (chrt -f $(QEMU_PRIO)) where the OS permits it, as a real bridge has its
# own processor: the host's loop (priority 50) must not starve it; QEMU_PRIO= runs it normally.
# QEMU_ARGS adds QEMU options.
QEMU_PRIO ?= 40
QEMU_CMD := $(QEMU) -M netduinoplus2 -nographic -monitor none -serial pty -serial pty -kernel $(QEMU_ELF)

qemu:
	@$(MAKE) -s QUIET=1 qemu-elf >&2
	@$(MAKE) -s qemu-tool >&2
	@if [ -n "$(QEMU_PRIO)" ] && chrt -f $(QEMU_PRIO) true 2>/dev/null; then \
	  exec chrt -f $(QEMU_PRIO) $(QEMU_CMD) $(QEMU_ARGS); \
	else \
	  exec $(QEMU_CMD) $(QEMU_ARGS); \
	fi

clean:
	rm -rf $(BUILD)
