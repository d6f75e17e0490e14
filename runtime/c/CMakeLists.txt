# libsepahrs (the runtime, the estimator's and the paper's generated kernels) and the example, as the Makefile:
#   cmake -S runtime/c -B build -DSEPAHRS_PRECISION=float && cmake --build build
#   cmake --install build --prefix /usr/local     headers, the library, sepahrs.pc and the CMake package:
#     find_package(sepahrs) gives sepahrs::sepahrs (double; float: sepahrs::sepahrs_float, libsepahrs_float.a)
# Options: SEPAHRS_WERROR (warnings as errors, CI's), SEPAHRS_BUILD_EXAMPLE and SEPAHRS_INSTALL (both ON only
# when this is the top-level project, OFF under add_subdirectory).
cmake_minimum_required(VERSION 3.13)
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/sepahrs.h SEPAHRS_VERSION_LINE REGEX "^#define SEPAHRS_VERSION \"")
string(REGEX REPLACE "^.*\"(.*)\"$" "\\1" SEPAHRS_VERSION "${SEPAHRS_VERSION_LINE}")
project(sepahrs VERSION ${SEPAHRS_VERSION} LANGUAGES C)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  set(SEPAHRS_TOP_LEVEL ON)
else()
  set(SEPAHRS_TOP_LEVEL OFF)
endif()
option(SEPAHRS_BUILD_EXAMPLE "Build the example" ${SEPAHRS_TOP_LEVEL})
option(SEPAHRS_INSTALL "Install the library, its headers, pkg-config file and CMake package" ${SEPAHRS_TOP_LEVEL})
option(SEPAHRS_WERROR "Treat warnings as errors" OFF)
set(SEPAHRS_PRECISION double CACHE STRING "double or float")
set_property(CACHE SEPAHRS_PRECISION PROPERTY STRINGS double float)
if(NOT SEPAHRS_PRECISION MATCHES "^(double|float)$")
  message(FATAL_ERROR "SEPAHRS_PRECISION must be double or float, not '${SEPAHRS_PRECISION}'")
endif()
set(GENERATED ${CMAKE_CURRENT_SOURCE_DIR}/../../generated/c)
include(GNUInstallDirs)

# The installed name: libsepahrs.a / sepahrs::sepahrs, or libsepahrs_float.a / sepahrs::sepahrs_float.
set(SEPAHRS_NAME sepahrs)
if(SEPAHRS_PRECISION STREQUAL "float")
  set(SEPAHRS_NAME sepahrs_float)
endif()

add_library(sepahrs STATIC sepahrs.c ${GENERATED}/sepahrs_filter_${SEPAHRS_PRECISION}.c
            ${GENERATED}/sepahrs_paper_${SEPAHRS_PRECISION}.c)
add_library(sepahrs::${SEPAHRS_NAME} ALIAS sepahrs)
target_include_directories(sepahrs PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                           $<BUILD_INTERFACE:${GENERATED}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(sepahrs PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                      OUTPUT_NAME ${SEPAHRS_NAME} EXPORT_NAME ${SEPAHRS_NAME})
if(SEPAHRS_PRECISION STREQUAL "float")
  target_compile_definitions(sepahrs PUBLIC SEPAHRS_FLOAT)
endif()
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  set(SEPAHRS_WARNINGS -pedantic -Wall -Wextra)
  if(SEPAHRS_WERROR)
    list(APPEND SEPAHRS_WARNINGS -Werror)
  endif()
  if(SEPAHRS_PRECISION STREQUAL "float")
    list(APPEND SEPAHRS_WARNINGS -Wdouble-promotion -Wfloat-conversion)
  endif()
  target_compile_options(sepahrs PRIVATE ${SEPAHRS_WARNINGS} -ffunction-sections -fdata-sections)
endif()
find_library(MATH_LIBRARY m)
if(MATH_LIBRARY)
  target_link_libraries(sepahrs PUBLIC m)
endif()

if(SEPAHRS_BUILD_EXAMPLE)
  add_executable(example example.c)
  target_link_libraries(example PRIVATE sepahrs)
  set_target_properties(example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(example PRIVATE ${SEPAHRS_WARNINGS})
  endif()
endif()

# runtime/c/Makefile's install writes the same package without CMake (the targets with the final paths, the version
# file as SameMinorVersion's): keep the two alike.
if(SEPAHRS_INSTALL)
  include(CMakePackageConfigHelpers)
  set(SEPAHRS_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/sepahrs)
  install(TARGETS sepahrs EXPORT sepahrs_targets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(FILES sepahrs.h ${GENERATED}/sepahrs_model.h ${GENERATED}/sepahrs_filter.h ${GENERATED}/sepahrs_paper.h
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # One targets file per precision, so both can be installed side by side; sepahrsConfig.cmake loads them all.
  install(EXPORT sepahrs_targets NAMESPACE sepahrs:: FILE sepahrs-${SEPAHRS_PRECISION}-targets.cmake
          DESTINATION ${SEPAHRS_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/sepahrsConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES sepahrsConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/sepahrsConfigVersion.cmake
          DESTINATION ${SEPAHRS_CMAKE_DIR})
  # The pkg-config file (the Makefile's template) for the prefix given at install time (cmake --install --prefix).
  if(IS_ABSOLUTE ${CMAKE_INSTALL_LIBDIR})
    set(SEPAHRS_PC_LIBDIR ${CMAKE_INSTALL_LIBDIR})
  else()
    set(SEPAHRS_PC_LIBDIR "\${prefix}/${CMAKE_INSTALL_LIBDIR}")
  endif()
  if(IS_ABSOLUTE ${CMAKE_INSTALL_INCLUDEDIR})
    set(SEPAHRS_PC_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR})
  else()
    set(SEPAHRS_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
  endif()
  if(SEPAHRS_PRECISION STREQUAL "float")
    set(SEPAHRS_PC_DEFINES " -DSEPAHRS_FLOAT")
  endif()
  set(SEPAHRS_PC ${CMAKE_CURRENT_BINARY_DIR}/${SEPAHRS_NAME}.pc)
  install(CODE "
    set(PREFIX \"\${CMAKE_INSTALL_PREFIX}\")
    set(LIBDIR [[${SEPAHRS_PC_LIBDIR}]])
    set(INCLUDEDIR [[${SEPAHRS_PC_INCLUDEDIR}]])
    set(NAME ${SEPAHRS_NAME})
    set(VERSION ${PROJECT_VERSION})
    set(PRECISION ${SEPAHRS_PRECISION})
    set(DEFINES \"${SEPAHRS_PC_DEFINES}\")
    configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/sepahrs.pc.in\" \"${SEPAHRS_PC}\" @ONLY)")
  install(FILES ${SEPAHRS_PC} DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
