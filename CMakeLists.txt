# Top-level build: used by scikit-build-core for `pip install` (and -e). The C core keeps its own
# standalone project in wtim_gym/csrc (with ctest); here it is added as a subdirectory and the CPython
# extension wtim_gym._wtim is built on top of it.
cmake_minimum_required(VERSION 3.18)
project(wtim_gym LANGUAGES C)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG" CACHE STRING "Release C flags" FORCE)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

# The C core: target `wtim` (static, PIC). Its C tests are not part of the wheel build.
set(WTIM_BUILD_TESTS OFF CACHE BOOL "Build the C tests of the core" FORCE)
add_subdirectory(wtim_gym/csrc)
set_target_properties(wtim PROPERTIES POSITION_INDEPENDENT_CODE ON)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module NumPy)

Python_add_library(_wtim MODULE WITH_SOABI wtim_gym/csrc/python/wtim_module.c)
target_link_libraries(_wtim PRIVATE wtim Python::NumPy)
target_include_directories(_wtim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/wtim_gym/csrc/include)
set_target_properties(_wtim PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # -ffp-contract=off as in the core: no fused multiply-adds, whatever the target's default
  target_compile_options(_wtim PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers
                                       -ffp-contract=off)
endif()

# wtim_gym._wtim_sim: the simulation's per-physics-step hot path (Coupler), on the same core.
# It is also a PyBullet plugin (wtim_bullet.c) that runs its physics steps through Bullet's C API.
Python_add_library(_wtim_sim MODULE WITH_SOABI wtim_gym/csrc/python/wtim_sim_module.c
                   wtim_gym/csrc/python/wtim_bullet.c wtim_gym/csrc/python/wtim_motor_py.c)
target_link_libraries(_wtim_sim PRIVATE wtim Python::NumPy ${CMAKE_DL_LIBS})
set_target_properties(_wtim_sim PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_wtim_sim PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers
                                           -ffp-contract=off)
endif()

install(TARGETS _wtim _wtim_sim LIBRARY DESTINATION wtim_gym)
# The YAML configuration tree ships inside the package as wtim_gym/configs.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/configs)
  install(DIRECTORY configs/ DESTINATION wtim_gym/configs)
endif()
