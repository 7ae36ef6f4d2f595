cmake_minimum_required(VERSION 3.18)
project(dotcal_native LANGUAGES C CXX)

# The compiler flags are mk/flags.mk's, mirrored here (CMake cannot include a
# makefile): C99 and C++17 without GNU extensions, the same warnings and
# defines. mk/check_flags.py, run by `make test`, fails when the two differ.
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(DOTCAL_C_WARNINGS -Wall -Wextra -Werror -Wshadow -Wstrict-prototypes)
set(DOTCAL_C_DEFINES _POSIX_C_SOURCE=200809L)
set(DOTCAL_CXX_WARNINGS -Wall -Wextra -Werror)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(pybind11 CONFIG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

get_filename_component(DOTCAL_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)

# The camera's own C code, compiled unchanged, so the host gets the camera's numbers.
file(GLOB DOTCAL_CORE_SRC CONFIGURE_DEPENDS
     "${DOTCAL_ROOT}/common/*.c"
     "${DOTCAL_ROOT}/firmware/vision/*.c")
add_library(dotcal_core STATIC ${DOTCAL_CORE_SRC})
target_include_directories(dotcal_core PUBLIC "${DOTCAL_ROOT}")
target_compile_options(dotcal_core PRIVATE ${DOTCAL_C_WARNINGS})
target_compile_definitions(dotcal_core PRIVATE ${DOTCAL_C_DEFINES})

# The product: codec, target, detector, camera model, solver (with
# convert.cpp, the conversions every binding shares, which _render compiles too).
file(GLOB_RECURSE DOTCAL_NATIVE_SRC CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/native/*.cpp")
list(REMOVE_ITEM DOTCAL_NATIVE_SRC
     "${CMAKE_CURRENT_SOURCE_DIR}/native/bind_render.cpp"
     "${CMAKE_CURRENT_SOURCE_DIR}/native/render_module.cpp")
pybind11_add_module(_native ${DOTCAL_NATIVE_SRC})
target_include_directories(_native PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/native")
target_compile_options(_native PRIVATE ${DOTCAL_CXX_WARNINGS})
target_link_libraries(_native PRIVATE dotcal_core Eigen3::Eigen)
install(TARGETS _native DESTINATION dotcal)

# The emulator's renderer, with its own copy of the camera model: the ground
# truth of tests and benchmarks, kept out of the product so the oracle and the
# code it checks never share a line. The wheel builds with it OFF.
option(DOTCAL_WITH_RENDER "Build dotcal._render, the ground-truth renderer for tests" ON)
if(DOTCAL_WITH_RENDER)
  file(GLOB DOTCAL_RENDER_SRC CONFIGURE_DEPENDS "${DOTCAL_ROOT}/firmware/hal/emu/render/*.c")
  add_library(dotcal_render STATIC ${DOTCAL_RENDER_SRC} "${DOTCAL_ROOT}/common/fixed.c")
  target_include_directories(dotcal_render PUBLIC "${DOTCAL_ROOT}")
  target_compile_options(dotcal_render PRIVATE ${DOTCAL_C_WARNINGS})
  target_compile_definitions(dotcal_render PRIVATE ${DOTCAL_C_DEFINES})
  target_link_libraries(dotcal_render PUBLIC m)

  pybind11_add_module(_render "${CMAKE_CURRENT_SOURCE_DIR}/native/render_module.cpp"
                      "${CMAKE_CURRENT_SOURCE_DIR}/native/bind_render.cpp"
                      "${CMAKE_CURRENT_SOURCE_DIR}/native/convert.cpp")
  target_include_directories(_render PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/native")
  target_compile_options(_render PRIVATE ${DOTCAL_CXX_WARNINGS})
  target_link_libraries(_render PRIVATE dotcal_render dotcal_core Eigen3::Eigen)
  install(TARGETS _render DESTINATION dotcal)
endif()
