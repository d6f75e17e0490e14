# Builds libsepahrs.a and the example. The library holds the runtime, the estimator's kernels
# (generated/c/sepahrs_filter_<precision>.c, what sepahrs.h needs) and the paper's
# (sepahrs_paper_<precision>.c: the example's simulation, a firmware's plain filter); a static link takes
# only the members a program calls, so the paper's kernels cost a program of the runtime alone nothing.
#   make                      double precision, into build/double/
#   make PRECISION=float      single precision (-DSEPAHRS_FLOAT), into build/float/
#   make BUILD=/tmp/x CC=clang ...   another folder or host compiler (the Cortex-M4F build: embedded/Makefile)
#   make WERROR=1             warnings as errors (CI's flags; not the default, so a newer compiler builds)
#   make install PREFIX=/usr/local [DESTDIR=/stage]   the headers, libsepahrs.a, sepahrs.pc and the CMake package
#                             (LIBDIR/cmake/sepahrs: find_package(sepahrs) gives sepahrs::sepahrs, as cmake --install)
#   make install PRECISION=float ...    libsepahrs_float.a, sepahrs_float.pc (Cflags -DSEPAHRS_FLOAT) and the
#                             target sepahrs::sepahrs_float (both precisions install side by side)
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
CMAKEDIR ?= $(LIBDIR)/cmake/sepahrs
VERSION := $(shell sed -n 's/^\#define SEPAHRS_VERSION "\(.*\)"$$/\1/p' $(HERE)/sepahrs.h)
VERSION_MAJOR := $(word 1,$(subst ., ,$(VERSION)))
VERSION_MINOR := $(word 2,$(subst ., ,$(VERSION)))
VERSION_MINOR_NEXT := $(shell expr $(VERSION_MINOR) + 1)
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

# The CMake package CMakeLists.txt installs, written here without CMake: sepahrsConfig.cmake itself (it loads every
# sepahrs-<precision>-targets.cmake beside it), this precision's imported target with the final paths (as the
# pkg-config file names the final prefix under DESTDIR) and the version file (SameMinorVersion, as
# write_basic_package_version_file's: a request for this major.minor at or below this version, or a range of this
# major.minor that holds it; no 32/64-bit check).
CMAKE_TARGETS := \
  '\# sepahrs::$(NAME), installed by runtime/c/Makefile (make install): $(PRECISION) precision.' \
  'if(NOT TARGET sepahrs::$(NAME))' \
  '  add_library(sepahrs::$(NAME) STATIC IMPORTED)' \
  '  set_target_properties(sepahrs::$(NAME) PROPERTIES' \
  '    IMPORTED_LOCATION "$(LIBDIR)/lib$(NAME).a"' \
  '    IMPORTED_LINK_INTERFACE_LANGUAGES "C"' \
  '    INTERFACE_INCLUDE_DIRECTORIES "$(INCLUDEDIR)"' \
  '    INTERFACE_LINK_LIBRARIES "m"' \
  $(if $(DEFINES),'    INTERFACE_COMPILE_DEFINITIONS "SEPAHRS_FLOAT"') \
  '  )' \
  'endif()'
CMAKE_VERSION_FILE := \
  '\# The version of sepahrs, installed by runtime/c/Makefile (make install): SameMinorVersion.' \
  'set(PACKAGE_VERSION "$(VERSION)")' \
  'set(PACKAGE_VERSION_COMPATIBLE FALSE)' \
  'if(PACKAGE_FIND_VERSION_RANGE)' \
  '  if(PACKAGE_FIND_VERSION_MIN_MAJOR EQUAL $(VERSION_MAJOR) AND PACKAGE_FIND_VERSION_MIN_MINOR EQUAL $(VERSION_MINOR)' \
  '     AND PACKAGE_VERSION VERSION_GREATER_EQUAL PACKAGE_FIND_VERSION_MIN' \
  '     AND ((PACKAGE_FIND_VERSION_RANGE_MAX STREQUAL "INCLUDE" AND PACKAGE_VERSION VERSION_LESS_EQUAL PACKAGE_FIND_VERSION_MAX' \
  '           AND PACKAGE_FIND_VERSION_MAX_MAJOR EQUAL $(VERSION_MAJOR) AND PACKAGE_FIND_VERSION_MAX_MINOR EQUAL $(VERSION_MINOR))' \
  '          OR (PACKAGE_FIND_VERSION_RANGE_MAX STREQUAL "EXCLUDE" AND PACKAGE_VERSION VERSION_LESS PACKAGE_FIND_VERSION_MAX' \
  '              AND PACKAGE_FIND_VERSION_MAX VERSION_LESS_EQUAL $(VERSION_MAJOR).$(VERSION_MINOR_NEXT))))' \
  '    set(PACKAGE_VERSION_COMPATIBLE TRUE)' \
  '  endif()' \
  'elseif(PACKAGE_FIND_VERSION_MAJOR EQUAL $(VERSION_MAJOR) AND PACKAGE_FIND_VERSION_MINOR EQUAL $(VERSION_MINOR)' \
  '       AND NOT PACKAGE_VERSION VERSION_LESS PACKAGE_FIND_VERSION)' \
  '  set(PACKAGE_VERSION_COMPATIBLE TRUE)' \
  '  if(PACKAGE_FIND_VERSION VERSION_EQUAL PACKAGE_VERSION)' \
  '    set(PACKAGE_VERSION_EXACT TRUE)' \
  '  endif()' \
  'endif()'

# The library under its installed name (double libsepahrs.a, float libsepahrs_float.a), its pkg-config file and
# the CMake package.
install: $(BUILD)/libsepahrs.a $(HERE)/sepahrs.pc.in $(HERE)/sepahrsConfig.cmake
	sed -e 's|@PREFIX@|$(PREFIX)|' -e 's|@LIBDIR@|$(LIBDIR)|' -e 's|@INCLUDEDIR@|$(INCLUDEDIR)|' \
	    -e 's|@NAME@|$(NAME)|g' -e 's|@VERSION@|$(VERSION)|' -e 's|@PRECISION@|$(PRECISION)|' \
	    -e 's|@DEFINES@|$(if $(DEFINES), $(DEFINES))|' $(HERE)/sepahrs.pc.in > $(BUILD)/$(NAME).pc
	printf '%s\n' $(CMAKE_TARGETS) > $(BUILD)/sepahrs-$(PRECISION)-targets.cmake
	printf '%s\n' $(CMAKE_VERSION_FILE) > $(BUILD)/sepahrsConfigVersion.cmake
	mkdir -p $(DESTDIR)$(INCLUDEDIR) $(DESTDIR)$(LIBDIR) $(DESTDIR)$(PKGCONFIGDIR) $(DESTDIR)$(CMAKEDIR)
	cp $(HEADERS) $(DESTDIR)$(INCLUDEDIR)/
	cp $(BUILD)/libsepahrs.a $(DESTDIR)$(LIBDIR)/lib$(NAME).a
	cp $(BUILD)/$(NAME).pc $(DESTDIR)$(PKGCONFIGDIR)/
	cp $(HERE)/sepahrsConfig.cmake $(BUILD)/sepahrsConfigVersion.cmake $(BUILD)/sepahrs-$(PRECISION)-targets.cmake \
	   $(DESTDIR)$(CMAKEDIR)/

$(BUILD):
	mkdir -p $@

clean:
	rm -rf $(BUILD)
