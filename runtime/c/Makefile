# Builds libsepahrs.a (runtime + generated kernels) and the example.
#   make                      double precision, into build/double/
#   make PRECISION=float      single precision (-DSEPAHRS_FLOAT), into build/float/
#   make BUILD=/tmp/x CC=arm-none-eabi-gcc ...   another folder or compiler
# -ffunction-sections/-fdata-sections let a firmware link (--gc-sections) drop unused kernels.

PRECISION ?= double
HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
GENERATED := $(HERE)/../../generated/c
BUILD ?= $(HERE)/build/$(PRECISION)

CFLAGS ?= -O2
LDFLAGS ?= -Wl,--gc-sections
WARNINGS := -std=c99 -pedantic -Wall -Wextra -Werror
ifeq ($(PRECISION),float)
  WARNINGS += -Wdouble-promotion -Wfloat-conversion
  DEFINES := -DSEPAHRS_FLOAT
else ifneq ($(PRECISION),double)
  $(error PRECISION must be double or float, not '$(PRECISION)')
endif
ALL_CFLAGS := $(WARNINGS) $(DEFINES) $(CFLAGS) -ffunction-sections -fdata-sections -I$(HERE) -I$(GENERATED)

OBJECTS := $(BUILD)/sepahrs.o $(BUILD)/sepahrs_kernels_$(PRECISION).o

.PHONY: all clean
all: $(BUILD)/libsepahrs.a $(BUILD)/example

$(BUILD)/sepahrs.o: $(HERE)/sepahrs.c $(HERE)/sepahrs.h $(GENERATED)/sepahrs_kernels_$(PRECISION).h | $(BUILD)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/sepahrs_kernels_$(PRECISION).o: $(GENERATED)/sepahrs_kernels_$(PRECISION).c | $(BUILD)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/libsepahrs.a: $(OBJECTS)
	$(AR) rcs $@ $^

$(BUILD)/example: $(HERE)/example.c $(BUILD)/libsepahrs.a
	$(CC) $(ALL_CFLAGS) $< -L$(BUILD) -lsepahrs -lm $(LDFLAGS) -o $@

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)
