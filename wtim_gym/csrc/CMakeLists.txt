# libwtim: the WTIM terramechanics core.  A standalone C11 project: a C user or another multibody
# code can build, test and link it without Python:
#   cmake -S wtim_gym/csrc -B build-c -DWTIM_BUILD_TESTS=ON && cmake --build build-c && ctest --test-dir build-c
cmake_minimum_required(VERSION 3.15)
project(wtim VERSION 0.1.0 LANGUAGES C)

option(WTIM_BUILD_TESTS "Build the C tests and register them with ctest" OFF)
option(WTIM_BUILD_SHARED "Also build libwtim as a shared library" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(WTIM_SOURCES
  src/wtim_params.c
  src/wtim_gauss_table.c
  src/wtim_cylinder.c
  src/wtim_sidewall.c
  src/wtim_forces.c
  src/wtim_frames.c
  src/wtim_steady.c
  src/wtim_world.c
  src/wtim_terrain.c
  src/wtim_plate.c
)

function(wtim_configure target)
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                              $<INSTALL_INTERFACE:include>)
  set_target_properties(${target} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
                                             POSITION_INDEPENDENT_CODE ON C_EXTENSIONS OFF)
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    # -fno-math-errno: the library never reads errno, and it lets sin/cos/sqrt inline.
    # -ffp-contract=off: no fused multiply-add, so that every build and the AVX2 clones of the
    # integration loops (WTIM__HOT in wtim_internal.h) round alike: bit-identical results.
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter -fno-math-errno
                                             -fno-trapping-math -ffp-contract=off)
  endif()
  find_library(WTIM_LIBM m)
  if(WTIM_LIBM)
    target_link_libraries(${target} PUBLIC ${WTIM_LIBM})
  endif()
endfunction()

add_library(wtim STATIC ${WTIM_SOURCES})
wtim_configure(wtim)

if(WTIM_BUILD_SHARED)
  add_library(wtim_shared SHARED ${WTIM_SOURCES})
  wtim_configure(wtim_shared)
  set_target_properties(wtim_shared PROPERTIES OUTPUT_NAME wtim)
endif()

if(PROJECT_IS_TOP_LEVEL)
  install(TARGETS wtim ARCHIVE DESTINATION lib)
  install(FILES include/wtim.h DESTINATION include)
endif()

if(WTIM_BUILD_TESTS)
  enable_testing()
  find_package(Threads)
  file(GLOB WTIM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.c)
  foreach(src ${WTIM_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    set_target_properties(${name} PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
    target_link_libraries(${name} PRIVATE wtim)
    if(Threads_FOUND)
      target_link_libraries(${name} PRIVATE Threads::Threads)
    endif()
    add_test(NAME ${name} COMMAND ${name})
  endforeach()
endif()
