# Cortex-M4F cross build of the runtime and its QEMU test programs (issue 6).
#   make                         libsepahrs_m4f.a, the minimal firmware and the size/stack report (with x-io
#                                Fusion's update beside it: its sources fetched by bench/peers.py)
#   make replay SAMPLES=dir      replay.elf (QEMU) and replay_host (gcc) for dir/replay_samples.h
#   make BUILD=/tmp/x ...        another build folder (default: build/ here)
# Needs arm-none-eabi-gcc with newlib (Debian: gcc-arm-none-eabi libnewlib-arm-none-eabi).

HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
RUNTIME := $(abspath $(HERE)/../runtime/c)
GENERATED := $(abspath $(HERE)/../generated/c)
BOARD := $(HERE)/cortex-m4
BUILD ?= $(HERE)/build
SAMPLES ?= $(BUILD)

CROSS ?= arm-none-eabi-
ARM_CC := $(CROSS)gcc
ARM_AR := $(CROSS)ar
HOST_CC ?= gcc
comma := ,
PYTHON ?= python3

# The flags of issue 6; -fcallgraph-info=su writes the call graph with frame sizes (.ci) next to each .su;
# -fno-math-errno lets sqrtf be the FPU's vsqrt.f32 (no errno, so no call into newlib for it).
ARCH := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
WARNINGS := -std=c99 -pedantic -Wall -Wextra -Werror -Wdouble-promotion -Wfloat-conversion
ARM_CFLAGS := $(ARCH) -O2 -fno-math-errno $(WARNINGS) -DSEPAHRS_FLOAT -ffunction-sections -fdata-sections -fstack-usage \
              -fcallgraph-info=su -I$(RUNTIME) -I$(GENERATED) -I$(BOARD)
ARM_LDFLAGS := $(ARCH) -nostartfiles -T $(BOARD)/mps2_an386.ld -Wl,--gc-sections --specs=nano.specs \
               --specs=nosys.specs
HOST_CFLAGS := -O2 -std=c99 -Wall -Wextra -Werror -DSEPAHRS_FLOAT -I$(RUNTIME) -I$(GENERATED)

# The library: the runtime, the estimator's kernels (sepahrs_filter) and the paper's (sepahrs_paper, for
# paper_orthogonal.elf; a program that calls none of them links no byte of it).
RUNTIME_HEADERS := $(RUNTIME)/sepahrs.h $(GENERATED)/sepahrs_filter.h $(GENERATED)/sepahrs_model.h
LIB_OBJECTS := $(BUILD)/sepahrs.o $(BUILD)/sepahrs_filter_float.o $(BUILD)/sepahrs_paper_float.o
BOARD_OBJECTS := $(BUILD)/startup.o

.PHONY: all lib report replay clean
all: lib $(BUILD)/minimal_orthogonal.elf $(BUILD)/all_functions.elf $(BUILD)/paper_orthogonal.elf \
     $(BUILD)/state_size.o report

lib: $(BUILD)/libsepahrs_m4f.a

$(BUILD)/sepahrs.o: $(RUNTIME)/sepahrs.c $(RUNTIME_HEADERS) | $(BUILD)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(BUILD)/sepahrs_%_float.o: $(GENERATED)/sepahrs_%_float.c $(GENERATED)/sepahrs_%.h $(GENERATED)/sepahrs_model.h \
                            | $(BUILD)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(BUILD)/startup.o: $(BOARD)/startup.c $(BOARD)/semihosting.h | $(BUILD)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(BUILD)/state_size.o: $(HERE)/state_size.c $(RUNTIME_HEADERS) | $(BUILD)
	$(ARM_CC) $(ARM_CFLAGS) -c $< -o $@

$(BUILD)/libsepahrs_m4f.a: $(LIB_OBJECTS)
	rm -f $@ && $(ARM_AR) rcs $@ $^

# The estimator's kernels built for the default estimator only (sepahrs_filter.h: SEPAHRS_ONLY_*: its kernel
# table refers to the heading-offset form's orthogonal kernels alone), in its own folder (its .su stays out of
# the report's frames): the minimal firmware's, without the online magnetometer calibration (off by default).
ONLY_DEFAULT := -DSEPAHRS_ONLY_ATTITUDE=SEPAHRS_ATTITUDE_HEADING_OFFSET -DSEPAHRS_ONLY_SCHEME=SEPAHRS_SCHEME_ORTHOGONAL \
                -DSEPAHRS_NO_MAG_CALIBRATION
ONLY_FILTER := $(BUILD)/only/sepahrs_filter_default.o
$(ONLY_FILTER): $(GENERATED)/sepahrs_filter_float.c $(GENERATED)/sepahrs_filter.h $(GENERATED)/sepahrs_model.h \
                | $(BUILD)
	mkdir -p $(BUILD)/only
	$(ARM_CC) $(ARM_CFLAGS) $(ONLY_DEFAULT) -c $< -o $@

$(BUILD)/minimal_orthogonal.elf: $(HERE)/minimal_orthogonal.c $(BOARD_OBJECTS) $(BUILD)/sepahrs.o $(ONLY_FILTER)
	$(ARM_CC) $(ARM_CFLAGS) $< $(BOARD_OBJECTS) $(BUILD)/sepahrs.o $(ONLY_FILTER) -lm $(ARM_LDFLAGS) \
	  -Wl,-Map=$(BUILD)/minimal_orthogonal.map -o $@

# The same program with the whole library, keeping every public function (-u; those the public headers declare,
# report.py --public): the call graph of the stack analysis.
$(BUILD)/all_functions.elf: PUBLIC = $(or $(shell $(PYTHON) $(HERE)/report.py --public),$(error report.py --public listed no function))
$(BUILD)/all_functions.elf: $(HERE)/minimal_orthogonal.c $(BOARD_OBJECTS) $(BUILD)/libsepahrs_m4f.a
	$(ARM_CC) $(ARM_CFLAGS) $< $(BOARD_OBJECTS) $(addprefix -Wl$(comma)-u$(comma),$(PUBLIC)) -L$(BUILD) \
	  -lsepahrs_m4f -lm $(ARM_LDFLAGS) -o $@

# The paper's 9D orthogonal update alone (the generated kernel called directly): the budget figures.
$(BUILD)/paper_orthogonal.elf: $(HERE)/paper_orthogonal.c $(BOARD_OBJECTS) $(BUILD)/libsepahrs_m4f.a
	$(ARM_CC) $(ARM_CFLAGS) $< $(BOARD_OBJECTS) -L$(BUILD) -lsepahrs_m4f -lm $(ARM_LDFLAGS) -o $@

# x-io Fusion's 9D update beside sepahrs' for the report (fusion_update.c), built with the same flags in its own
# folder (its .su stay out of sepahrs' frames). Its C core comes from bench/peers.py (the imufusion 1.3.3 sdist,
# fetched into a cache, never committed); without it (offline) nothing is built and the report reads n/a.
FUSION_BUILD := $(BUILD)/fusion
$(FUSION_BUILD)/fusion_update.elf: $(HERE)/fusion_update.c $(HERE)/../bench/fusion_settings.h $(BOARD_OBJECTS) \
                                  $(HERE)/../bench/peers.py
	mkdir -p $(FUSION_BUILD)
	if sources=$$($(PYTHON) $(HERE)/../bench/peers.py fusion); then \
	  $(ARM_CC) $(ARM_CFLAGS) -c $$sources/FusionAhrs.c -o $(FUSION_BUILD)/FusionAhrs.o && \
	  $(ARM_CC) $(ARM_CFLAGS) -I$$sources -I$(HERE)/../bench $< $(FUSION_BUILD)/FusionAhrs.o $(BOARD_OBJECTS) -lm $(ARM_LDFLAGS) -o $@; \
	fi

# Madgwick's and Mahony's 9D updates beside them (classic_update.c calling bench/classic_filters.h's updates,
# compiled in their own object, classic_filters.c), with the same flags in their own folder.
CLASSIC_BUILD := $(BUILD)/classic
CLASSIC_HEADER := $(HERE)/../bench/classic_filters.h
$(CLASSIC_BUILD)/classic_filters.o: $(HERE)/classic_filters.c $(CLASSIC_HEADER)
	mkdir -p $(CLASSIC_BUILD)
	$(ARM_CC) $(ARM_CFLAGS) -I$(HERE)/../bench -c $< -o $@

$(CLASSIC_BUILD)/%_update.elf: $(HERE)/classic_update.c $(CLASSIC_HEADER) $(CLASSIC_BUILD)/classic_filters.o \
                               $(BOARD_OBJECTS)
	$(ARM_CC) $(ARM_CFLAGS) -I$(HERE)/../bench -DCLASSIC_UPDATE=$*_update $< $(CLASSIC_BUILD)/classic_filters.o \
	  $(BOARD_OBJECTS) -lm $(ARM_LDFLAGS) -o $@

report: $(BUILD)/minimal_orthogonal.elf $(BUILD)/all_functions.elf $(BUILD)/paper_orthogonal.elf $(BUILD)/state_size.o \
        $(FUSION_BUILD)/fusion_update.elf $(CLASSIC_BUILD)/madgwick_update.elf $(CLASSIC_BUILD)/mahony_update.elf
	$(PYTHON) $(HERE)/report.py --build $(BUILD) --cross $(CROSS)

# REPLAY_DEFINES: e.g. -DREPLAY_ONLY=0 -DREPLAY_LIMIT=100 -DREPLAY_QUIET; REPLAY_NAME names the outputs.
REPLAY_DEFINES ?=
REPLAY_NAME ?= replay
replay: $(BUILD)/$(REPLAY_NAME).elf $(BUILD)/$(REPLAY_NAME)_host

$(BUILD)/$(REPLAY_NAME).elf: $(HERE)/replay.c $(SAMPLES)/replay_samples.h $(BOARD_OBJECTS) $(BUILD)/libsepahrs_m4f.a
	$(ARM_CC) $(ARM_CFLAGS) -DSEPAHRS_SEMIHOSTING $(REPLAY_DEFINES) -I$(SAMPLES) $< $(BOARD_OBJECTS) \
	  -L$(BUILD) -lsepahrs_m4f -lm $(ARM_LDFLAGS) -o $@

$(BUILD)/$(REPLAY_NAME)_host: $(HERE)/replay.c $(SAMPLES)/replay_samples.h $(RUNTIME)/sepahrs.c \
                              $(GENERATED)/sepahrs_filter_float.c $(RUNTIME_HEADERS)
	$(HOST_CC) $(HOST_CFLAGS) $(REPLAY_DEFINES) -I$(SAMPLES) $< $(RUNTIME)/sepahrs.c \
	  $(GENERATED)/sepahrs_filter_float.c -lm -o $@

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)
