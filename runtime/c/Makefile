# Builds libsepahrs.a and the example. The library holds the runtime, the estimator's kernels
# (generated/c/sepahrs_filter_<precision>.c, what sepahrs.h needs) and the paper's
# (sepahrs_paper_<precision>.c: the example's simulation, a firmware's plain filter); a static link takes
# only the members a program calls, so the paper's kernels cost a program of the runtime alone nothing.
#   make                      double precision, into build/double/
#   make PRECISION=float      single precision (-DSEPAHRS_FLOAT), into build/float/
#   make BUILD=/tmp/x CC=clang ...   another folder or host compiler (the Cortex-M4F build: embedded/Makefile)
#   make WERROR=1             warnings as errors (CI's flags; not the default, so a newer compiler builds)
#   make install PREFIX=/usr/local [DESTDIR=/stage]   the headers, libsepahrs.a and sepahrs.pc
#   make install PRECISION=float ...    libsepahrs_float.a and sepahrs_float.pc (Cflags -DSEPAHRS_FLOAT)
# -ffunction-sections/-fdata-sections let a firmware link (--gc-sections) drop unused kernels.

PRECISION ?= double
HERE := $(patsubst %/,%,$(dir $(abspath $(lastword $(MAKEFILE_LIST)))))
GENERATED := $(abspath $(HERE)/../../generated/c)
BUILD ?= $(HERE)/build/$(PRECISION)

CFLAGS ?= -O2
LDFLAGS ?= -Wl,--gc-sections
WARNINGS := -std=c99 -pedantic -Wall -Wextra
ifeq ($(WERROR),1)
  WARNINGS += -Werror
endif
NAME := sepahrs
ifeq ($(PRECISION),float)
  WARNINGS += -Wdouble-promotion -Wfloat-conversion
  DEFINES := -DSEPAHRS_FLOAT
  NAME := sepahrs_float
else ifneq ($(PRECISION),double)
  $(error PRECISION must be double or float, not '$(PRECISION)')
endif
ALL_CFLAGS := $(WARNINGS) $(DEFINES) $(CFLAGS) -ffunction-sections -fdata-sections -I$(HERE) -I$(GENERATED)

OBJECTS := $(BUILD)/sepahrs.o $(BUILD)/sepahrs_filter_$(PRECISION).o $(BUILD)/sepahrs_paper_$(PRECISION).o

PREFIX ?= /usr/local
LIBDIR ?= $(PREFIX)/lib
INCLUDEDIR ?= $(PREFIX)/include
PKGCONFIGDIR ?= $(LIBDIR)/pkgconfig
VERSION := $(shell sed -n 's/^\#define SEPAHRS_VERSION "\(.*\)"$$/\1/p' $(HERE)/sepahrs.h)
# What a program of the library includes: the runtime's header and the generated ones it and the paper's need.
HEADERS := $(HERE)/sepahrs.h $(GENERATED)/sepahrs_model.h $(GENERATED)/sepahrs_filter.h $(GENERATED)/sepahrs_paper.h

.PHONY: all clean install
all: $(BUILD)/libsepahrs.a $(BUILD)/example

$(BUILD)/sepahrs.o: $(HERE)/sepahrs.c $(HERE)/sepahrs.h $(GENERATED)/sepahrs_filter.h $(GENERATED)/sepahrs_model.h \
                   | $(BUILD)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/sepahrs_%_$(PRECISION).o: $(GENERATED)/sepahrs_%_$(PRECISION).c $(GENERATED)/sepahrs_%.h \
                                   $(GENERATED)/sepahrs_model.h | $(BUILD)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/libsepahrs.a: $(OBJECTS)
	$(AR) rcs $@ $^

$(BUILD)/example: $(HERE)/example.c $(HERE)/sepahrs.h $(GENERATED)/sepahrs_paper.h $(BUILD)/libsepahrs.a
	$(CC) $(ALL_CFLAGS) $< -L$(BUILD) -lsepahrs -lm $(LDFLAGS) -o $@

# The library under its installed name (double libsepahrs.a, float libsepahrs_float.a) and its pkg-config file.
install: $(BUILD)/libsepahrs.a $(HERE)/sepahrs.pc.in
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@NAME@|$(NAME)|g' -e 's|@VERSION@|$(VERSION)|' -e 's|@PRECISION@|$(PRECISION)|' \
	    -e 's|@DEFINES@|$(if $(DEFINES), $(DEFINES))|' $(HERE)/sepahrs.pc.in > $(BUILD)/$(NAME).pc
	mkdir -p $(DESTDIR)$(INCLUDEDIR) $(DESTDIR)$(LIBDIR) $(DESTDIR)$(PKGCONFIGDIR)
	cp $(HEADERS) $(DESTDIR)$(INCLUDEDIR)/
	cp $(BUILD)/libsepahrs.a $(DESTDIR)$(LIBDIR)/lib$(NAME).a
	cp $(BUILD)/$(NAME).pc $(DESTDIR)$(PKGCONFIGDIR)/

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)
